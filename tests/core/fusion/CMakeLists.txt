mvhsi_add_gtest(test_core_fusion SOURCES fusion_test.cpp LIBS mvhsi_fusion opencv_calib3d opencv_imgproc)
# Acceptance of the whole pipeline on renders of the simulated rig (minutes of rendering and
# reconstruction): labelled slow.
mvhsi_add_gtest(test_core_fusion_sim SOURCES sim_acceptance_test.cpp
  LIBS mvhsi_pipeline mvhsi_sim LABELS slow TIMEOUT 600)
add_dependencies(test_core_fusion_sim mvhsi)
target_compile_definitions(test_core_fusion_sim PRIVATE MVHSI_CLI_PATH="$<TARGET_FILE:mvhsi>")
