mvhsi_add_gtest(test_core_calib
  SOURCES camera_model_test.cpp board_test.cpp mono_calibration_test.cpp calibration_file_test.cpp stereo_calibration_test.cpp cli_test.cpp
  LIBS mvhsi_calib mvhsi_io nlohmann_json::nlohmann_json)
# The CLI tests run the mvhsi binary.
add_dependencies(test_core_calib mvhsi)
