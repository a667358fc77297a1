mvhsi_add_gtest(test_core_stereo
  SOURCES ncc_matcher_test.cpp stereo_matcher_test.cpp disparity_io_test.cpp synthetic_pair_test.cpp
          disparity_metrics_test.cpp
  LIBS mvhsi_stereo)
