if(TARGET mvhsi_test_stereo_support)
  mvhsi_add_benchmark(bench_stereo SOURCES stereo_bench.cpp LIBS mvhsi_stereo mvhsi_test_stereo_support)
endif()
# stereo_cli_report: `mvhsi stereo` as a whole process against a StereoBM program with the same I/O (a report).
if(TARGET mvhsi_test_stereo_support)
  add_executable(stereo_cli_report stereo_cli_report.cpp)
  target_link_libraries(stereo_cli_report PRIVATE mvhsi_stereo mvhsi_test_stereo_support opencv_calib3d
                                                  opencv_imgcodecs mvhsi_build_flags)
endif()
