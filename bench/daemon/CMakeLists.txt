mvhsi_add_benchmark(bench_daemon_capture SOURCES capture_bench.cpp LIBS mvhsi_daemon_core)
mvhsi_add_benchmark(bench_daemon_status SOURCES status_bench.cpp LIBS mvhsi_daemon_grpc)
mvhsi_add_benchmark(bench_daemon_sweep SOURCES sweep_bench.cpp LIBS mvhsi_daemon_core)
# processing_report: a real capture processed as mvhsid does it, cold (a process per capture) and warm (the
# worker), by stage, beside the in-process reconstruction time of the same shot (a report, not a benchmark).
add_executable(processing_report processing_report.cpp)
target_link_libraries(processing_report PRIVATE mvhsi_daemon_core mvhsi_pipeline mvhsi_recon mvhsi_views mvhsi_build_flags)
# load_report: the real mvhsid under 100 loopback clients while captures run back to back (issue 19's load
# test). CI runs it bounded with --check: no error, every capture OK, resident memory growth under the bound.
add_executable(load_report load_report.cpp)
target_link_libraries(load_report PRIVATE mvhsi_base mvhsi_proto fmt::fmt mvhsi_build_flags)
add_dependencies(load_report mvhsid)
add_test(NAME DaemonLoad.HundredClientsWhileCapturesRunBackToBack
  COMMAND load_report --clients 100 --captures 8 --max-rss-growth-mib 64 --check)
set_tests_properties(DaemonLoad.HundredClientsWhileCapturesRunBackToBack PROPERTIES
  LABELS "integration;load" TIMEOUT 240)
