mvhsi_add_gtest(test_sim
  SOURCES geometry_test.cpp render_test.cpp spectral_test.cpp scenes_test.cpp
  LIBS mvhsi_sim)
