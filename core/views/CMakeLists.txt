# mvhsi_views: the five views of a multiview shot (split/flip, layout from the tube geometry), the rig
# model and file, and the real–virtual stereo calibration of the mirror rig.
add_library(mvhsi_views multiview.cpp rig.cpp rig_adjustment.cpp rig_problem.cpp rig_report.cpp tube_end.cpp
  rig_calibration.cpp)
target_link_libraries(mvhsi_views PUBLIC mvhsi_calib mvhsi_io opencv_core opencv_imgproc opencv_calib3d Eigen3::Eigen)
