# CCD ↔ DSLR centre-view co-registration (SIFT + RANSAC), stored transforms, map warping.
add_library(mvhsi_registration registration.cpp)
target_link_libraries(mvhsi_registration PUBLIC mvhsi_base opencv_core
  PRIVATE mvhsi_io opencv_imgproc opencv_features2d opencv_flann opencv_calib3d nlohmann_json::nlohmann_json)
