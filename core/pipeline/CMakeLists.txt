# mvhsi_pipeline: the processing pipeline (`mvhsi fuse`, the daemon's processing command): one capture →
# oximetry, reconstruction, registration, StO2 on the surface, results.json.
add_library(mvhsi_pipeline pipeline.cpp stages.cpp surface_provider.cpp)
target_link_libraries(mvhsi_pipeline PUBLIC mvhsi_fusion mvhsi_oximetry mvhsi_registration mvhsi_recon mvhsi_views
  mvhsi_calib mvhsi_io mvhsi_capture PRIVATE opencv_imgproc)
