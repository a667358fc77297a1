mvhsi_add_gtest(test_core_io SOURCES ply_test.cpp tiff_test.cpp json_test.cpp LIBS mvhsi_io opencv_imgcodecs)
