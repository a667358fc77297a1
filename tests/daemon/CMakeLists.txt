# The simulated daemon below its server that daemon_fixture.h (and the gRPC fuzz target) build on.
add_library(mvhsi_test_sim_daemon STATIC support/sim_daemon_core.cpp)
target_link_libraries(mvhsi_test_sim_daemon PUBLIC mvhsi_daemon_core mvhsi_build_flags)

# Daemon internals without gRPC: storage, catalogue, reconciliation, sequencer, config, controller, preview.
mvhsi_add_gtest(test_daemon
  SOURCES storage/storage_test.cpp sequencer/sequencer_test.cpp devices/device_manager_test.cpp
          controller/operator_prompts_test.cpp
          config/daemon_config_test.cpp processing/processing_runner_test.cpp processing/processing_worker_test.cpp
          controller/capture_controller_test.cpp controller/request_checks_test.cpp
          controller/processing_cancel_test.cpp
          preview/preview_hub_test.cpp sequencer/frame_writer_test.cpp sequencer/still_collector_test.cpp
  LIBS mvhsi_daemon_core mvhsi_test_sim_daemon mvhsi_drivers_v4l2_device_fake)
target_compile_definitions(test_daemon PRIVATE MVHSI_TEST_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# systemd/mvhsid.service passes `systemd-analyze verify` (skipped where systemd-analyze is missing).
add_test(NAME systemd_unit_verify
  COMMAND ${PROJECT_SOURCE_DIR}/systemd/verify_unit.sh ${PROJECT_SOURCE_DIR}/systemd/mvhsid.service $<TARGET_FILE:mvhsid>)
set_tests_properties(systemd_unit_verify PROPERTIES LABELS unit SKIP_RETURN_CODE 77 TIMEOUT 60)

# The gRPC server in-process over loopback: request checking, stream endings, the enum twins.
mvhsi_add_gtest(test_daemon_server SOURCES server/daemon_server_test.cpp LIBS mvhsi_daemon_grpc mvhsi_test_sim_daemon)

# Access control in-process: the role table RPC by RPC, tokens, the audit trail, the stream limits.
mvhsi_add_gtest(test_daemon_auth SOURCES auth/auth_units_test.cpp auth/auth_server_test.cpp
  LIBS mvhsi_daemon_grpc mvhsi_test_sim_daemon)
# Protocol files and the protocol runner on a fake rig with a virtual clock.
mvhsi_add_gtest(test_daemon_protocol
  SOURCES protocol/protocol_file_test.cpp protocol/runner_test.cpp protocol/runner_interruptions_test.cpp
    protocol/processing_results_test.cpp
  LIBS mvhsi_daemon_core)
