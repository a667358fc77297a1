# mvhsi_calib: camera model, chessboard detection, mono and stereo calibration, mirror geometry,
# rectification, calibration files (OpenCV YAML + ROS camera_info).
add_library(mvhsi_calib camera_model.cpp board.cpp mono_calibration.cpp calibration_file.cpp mirror.cpp rectify.cpp stereo_calibration.cpp)
target_link_libraries(mvhsi_calib PUBLIC mvhsi_base mvhsi_io opencv_core opencv_calib3d opencv_imgproc Eigen3::Eigen)
