# StO2 on the 3-D surface: sampling the oximetry maps at reconstructed points, fused PLY, centre-view maps and
# overlay, region statistics. The pipeline that runs it on a capture is core/pipeline.
add_library(mvhsi_fusion fusion.cpp)
target_link_libraries(mvhsi_fusion PUBLIC mvhsi_oximetry mvhsi_registration mvhsi_calib mvhsi_io
  PRIVATE opencv_imgproc)
