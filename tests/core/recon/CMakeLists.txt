mvhsi_add_gtest(test_core_recon SOURCES fusion_test.cpp mesh_test.cpp hole_fill_test.cpp evidence_test.cpp
  reconstructor_test.cpp capture_test.cpp
  LIBS mvhsi_recon mvhsi_views mvhsi_io nlohmann_json::nlohmann_json)
add_dependencies(test_core_recon mvhsi)
# Acceptance on the simulated rig: renders (cached in <build>/test-cache) and full-resolution calibration,
# reconstruction and metrology; minutes of CPU, hence `slow`.
if(TARGET mvhsi_sim)
  mvhsi_add_gtest(test_core_recon_sim SOURCES sim_acceptance_test.cpp sim_weak_texture_test.cpp
    LIBS mvhsi_test_sim_support mvhsi_metrology mvhsi_recon mvhsi_views LABELS slow TIMEOUT 900)
endif()
