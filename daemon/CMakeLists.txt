# mvhsid: configuration, storage (capture directories, manifests, SQLite catalogue, reconciliation),
# the capture sequencer, the processing runner, the device manager (mvhsi_daemon_core, no gRPC), the gRPC
# services (mvhsi_daemon_grpc) and the executable.
add_library(mvhsi_daemon_core
  config/daemon_config.cpp
  storage/capture_store.cpp storage/catalogue.cpp storage/reconcile.cpp
  sequencer/sequencer.cpp sequencer/capture_plan.cpp sequencer/capture_steps.cpp sequencer/capture_optics.cpp
  sequencer/step_files.cpp sequencer/frame_writer.cpp sequencer/still_collector.cpp)
target_link_libraries(mvhsi_daemon_core PUBLIC
  mvhsi_base mvhsi_capture mvhsi_io mvhsi_drivers_rig spdlog::spdlog nlohmann_json::nlohmann_json SQLite::SQLite3
  opencv_core opencv_imgproc opencv_imgcodecs Threads::Threads)
target_sources(mvhsi_daemon_core PRIVATE
  devices/device_manager.cpp devices/device_supervisor.cpp devices/operator_action.cpp processing/child_process.cpp
  processing/processing_runner.cpp preview/preview_hub.cpp
  controller/event_hub.cpp controller/capture_controller.cpp controller/capture_controller_rig.cpp controller/capture_controller_processing.cpp controller/capture_query.cpp
  controller/daemon_status.cpp controller/operator_prompts.cpp controller/request_checks.cpp)

# Protocol runs (daemon/protocol): the shipped protocols are embedded from daemon/protocols/*.yaml.
file(GLOB mvhsi_protocol_files CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/protocols/*.yaml)
list(SORT mvhsi_protocol_files)
set(MVHSI_PROTOCOL_ENTRIES "")
foreach(f ${mvhsi_protocol_files})
  file(READ ${f} content)
  get_filename_component(n ${f} NAME)
  string(APPEND MVHSI_PROTOCOL_ENTRIES "    {\"${n}\", R\"mvhsiprotocol(${content})mvhsiprotocol\"},\n")
endforeach()
configure_file(protocol/protocols_data.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/protocols_data.cpp @ONLY)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${mvhsi_protocol_files})
target_sources(mvhsi_daemon_core PRIVATE
  protocol/protocol_file.cpp protocol/protocol_library.cpp ${CMAKE_CURRENT_BINARY_DIR}/protocols_data.cpp
  protocol/run_documents.cpp protocol/processing_results.cpp protocol/suspenders.cpp protocol/rig_probe.cpp
  protocol/protocol_runner.cpp protocol/run_execution.cpp protocol/run_stage.cpp
  protocol/controller_run_rig.cpp)

add_library(mvhsi_daemon_grpc
  server/daemon_server.cpp server/conversions.cpp server/streams.cpp server/devices_service.cpp
  server/captures_service.cpp server/daemon_service.cpp server/preview_service.cpp server/scenes_service.cpp
  server/device_event_stream.cpp
  server/stream_limits.cpp server/protocols_service.cpp server/run_stream.cpp server/run_conversions.cpp
  auth/rpc_roles.cpp auth/token_store.cpp auth/identity.cpp auth/server_security.cpp auth/auth_processor.cpp
  auth/audit_log.cpp auth/audit_interceptor.cpp)
target_link_libraries(mvhsi_daemon_grpc PUBLIC mvhsi_daemon_core mvhsi_proto gRPC::grpc++ gRPC::grpc++_reflection
  PRIVATE OpenSSL::Crypto OpenSSL::SSL)

add_executable(mvhsid main.cpp auth/token_command.cpp auth/server_options.cpp)
target_link_libraries(mvhsid PRIVATE mvhsi_daemon_grpc CLI11::CLI11 PkgConfig::SYSTEMD mvhsi_build_flags)
target_compile_definitions(mvhsid PRIVATE
  MVHSI_SOURCE_SIM_CONFIG="${CMAKE_CURRENT_SOURCE_DIR}/config/sim-rig.yaml"
  MVHSI_INSTALLED_SIM_CONFIG="${CMAKE_INSTALL_PREFIX}/share/mvhsi/sim-rig.yaml")
install(TARGETS mvhsid RUNTIME DESTINATION bin)
install(FILES config/sim-rig.yaml DESTINATION share/mvhsi)
install(FILES ${mvhsi_protocol_files} DESTINATION share/mvhsi/protocols)
install(FILES ${PROJECT_SOURCE_DIR}/systemd/mvhsi.sysusers.conf DESTINATION lib/sysusers.d RENAME mvhsi.conf)
