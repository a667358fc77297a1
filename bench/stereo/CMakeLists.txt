if(TARGET mvhsi_test_stereo_support)
  mvhsi_add_benchmark(bench_stereo SOURCES stereo_bench.cpp LIBS mvhsi_stereo mvhsi_test_stereo_support)
endif()
