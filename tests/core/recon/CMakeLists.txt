mvhsi_add_gtest(test_core_recon SOURCES fusion_test.cpp mesh_test.cpp reconstructor_test.cpp capture_test.cpp
  LIBS mvhsi_recon mvhsi_views mvhsi_io nlohmann_json::nlohmann_json)
add_dependencies(test_core_recon mvhsi)
