mvhsi_add_gtest(test_core_spectral
  SOURCES extinction_test.cpp reflectance_test.cpp envi_test.cpp tiff_capture_test.cpp
  LIBS mvhsi_spectral opencv_imgcodecs nlohmann_json::nlohmann_json)
