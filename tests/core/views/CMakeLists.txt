mvhsi_add_gtest(test_core_views SOURCES multiview_test.cpp rig_test.cpp rig_calibration_test.cpp LIBS mvhsi_views)
