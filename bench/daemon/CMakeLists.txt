mvhsi_add_benchmark(bench_daemon_capture SOURCES capture_bench.cpp LIBS mvhsi_daemon_core)
mvhsi_add_benchmark(bench_daemon_status SOURCES status_bench.cpp LIBS mvhsi_daemon_grpc)
mvhsi_add_benchmark(bench_daemon_sweep SOURCES sweep_bench.cpp LIBS mvhsi_daemon_core)
# processing_report: a real capture processed as mvhsid does it, cold (a process per capture) and warm (the
# worker), by stage, beside the in-process reconstruction time of the same shot (a report, not a benchmark).
add_executable(processing_report processing_report.cpp)
target_link_libraries(processing_report PRIVATE mvhsi_daemon_core mvhsi_recon mvhsi_views mvhsi_build_flags)
