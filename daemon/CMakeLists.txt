# mvhsid: configuration, storage (capture directories, TIFF, manifests, SQLite catalogue, reconciliation),
# the capture sequencer, the processing runner, the device manager (mvhsi_daemon_core, no gRPC), the gRPC
# services (mvhsi_daemon_grpc) and the executable.
add_library(mvhsi_daemon_core
  config/daemon_config.cpp
  storage/manifest.cpp storage/tiff_io.cpp storage/capture_store.cpp storage/catalogue.cpp storage/reconcile.cpp
  sequencer/sequencer.cpp)
target_link_libraries(mvhsi_daemon_core PUBLIC
  mvhsi_base mvhsi_drivers_rig spdlog::spdlog nlohmann_json::nlohmann_json TIFF::TIFF SQLite::SQLite3
  opencv_core opencv_imgproc opencv_imgcodecs Threads::Threads)
