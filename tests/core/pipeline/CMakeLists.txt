mvhsi_add_gtest(test_core_pipeline SOURCES pipeline_test.cpp fuse_cli_test.cpp
  LIBS mvhsi_pipeline opencv_calib3d opencv_imgproc)
# The CLI test runs the mvhsi binary.
add_dependencies(test_core_pipeline mvhsi)
target_compile_definitions(test_core_pipeline PRIVATE MVHSI_CLI_PATH="$<TARGET_FILE:mvhsi>")
