# mvhsictl's pieces that need no daemon: the run report from documents and surfaces.
mvhsi_add_gtest(test_mvhsictl_report SOURCES protocol_report_test.cpp LIBS mvhsictl_report opencv_imgcodecs)
