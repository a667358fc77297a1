mvhsi_add_gtest(test_core_metrology SOURCES fit_test.cpp axial_test.cpp wound_test.cpp
  LIBS mvhsi_metrology mvhsi_recon nlohmann_json::nlohmann_json)
