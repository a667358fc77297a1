mvhsi_add_gtest(test_core_stereo
  SOURCES ncc_matcher_test.cpp stereo_matcher_test.cpp disparity_io_test.cpp synthetic_pair_test.cpp
          disparity_metrics_test.cpp surface_refine_test.cpp
  LIBS mvhsi_stereo mvhsi_test_stereo_support)

# Runs the `mvhsi` binary (built first) on PNG files in a temporary directory.
if(TARGET mvhsi)
  mvhsi_add_gtest(test_core_stereo_cli SOURCES stereo_cli_test.cpp
    LIBS mvhsi_stereo mvhsi_test_stereo_support nlohmann_json::nlohmann_json
    LABELS integration)
  add_dependencies(test_core_stereo_cli mvhsi)
  target_compile_definitions(test_core_stereo_cli PRIVATE MVHSI_EXE="$<TARGET_FILE:mvhsi>")
endif()
