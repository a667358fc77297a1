# mvhsi_recon: rectification per pair, matching through core/stereo, triangulation, 4-pair fusion, organised
# point cloud, depth map, triangle mesh; the end-to-end reconstruction of a capture directory.
add_library(mvhsi_recon
  point_cloud.cpp
  mesh.cpp
  local_surface.cpp
  hole_fill.cpp
  match_precision.cpp
  depth_fusion.cpp
  single_pair.cpp
  reconstructor.cpp
  capture.cpp)
target_link_libraries(mvhsi_recon PRIVATE mvhsi_capture PUBLIC mvhsi_views mvhsi_calib mvhsi_stereo mvhsi_io opencv_core opencv_imgproc opencv_calib3d nlohmann_json::nlohmann_json)
