mvhsi_add_gtest(test_sim
  SOURCES geometry_test.cpp render_test.cpp light_grid_test.cpp variable_blur_test.cpp spectral_test.cpp scenes_test.cpp random_test.cpp texture_test.cpp
  LIBS mvhsi_sim)
if(TARGET mvhsi_sim_rig_renderer)
  mvhsi_add_gtest(test_sim_rig_renderer SOURCES rig_renderer_test.cpp LIBS mvhsi_sim_rig_renderer)
endif()
