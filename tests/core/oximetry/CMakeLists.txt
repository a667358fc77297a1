mvhsi_add_gtest(test_core_oximetry
  SOURCES oximetry_test.cpp maps_test.cpp render_test.cpp tissue_map_test.cpp oximetry_cli_test.cpp calibration_test.cpp
  LIBS mvhsi_oximetry opencv_imgcodecs)
# The CLI test runs the mvhsi binary.
add_dependencies(test_core_oximetry mvhsi)
target_compile_definitions(test_core_oximetry PRIVATE MVHSI_CLI_PATH="$<TARGET_FILE:mvhsi>")
# StO2 accuracy on tissue computed by the simulator's forward models (diffusion and Monte Carlo).
mvhsi_add_gtest(test_core_oximetry_sim SOURCES mismatched_model_test.cpp tissue_map_sim_test.cpp
  LIBS mvhsi_oximetry mvhsi_sim mvhsi_test_skin_patches mvhsi_test_sto2_scene)

mvhsi_add_gtest(test_core_kinetics SOURCES kinetics_test.cpp vertex_kinetics_test.cpp LIBS mvhsi_kinetics)
# 3-D snapshots: the renderer alone (no spectral code), as mvhsictl links it.
mvhsi_add_gtest(test_core_surface_snapshot SOURCES surface_snapshot_test.cpp LIBS mvhsi_sto2_render)
