# StO2 on the 3-D surface: sampling the oximetry maps at reconstructed points, fused PLY, region statistics,
# and fuseCapture (`mvhsi fuse`).
add_library(mvhsi_fusion fusion.cpp fuse_capture.cpp recon_surface.cpp)
target_link_libraries(mvhsi_fusion PUBLIC mvhsi_oximetry mvhsi_registration mvhsi_recon mvhsi_views mvhsi_calib mvhsi_io
  PRIVATE mvhsi_capture opencv_imgproc opencv_imgcodecs)
