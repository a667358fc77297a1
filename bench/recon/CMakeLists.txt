# bench_recon: a full-resolution 5-view shot (rendered by the sim) → fused cloud + mesh, against OpenCV
# StereoBM on the same four rectified pairs in the same run.
if(TARGET mvhsi_test_sim_support)
  mvhsi_add_benchmark(bench_recon SOURCES recon_bench.cpp LIBS mvhsi_recon mvhsi_sim mvhsi_views mvhsi_test_sim_support
                      opencv_calib3d)
endif()
# recon_realism: the metrology table with each realism effect of the sim switched on (a report, not a timing
# benchmark; shares the acceptance tests' render cache and truth comparisons).
if(TARGET mvhsi_test_sim_support)
  add_executable(recon_realism recon_realism.cpp)
  target_link_libraries(recon_realism PRIVATE mvhsi_test_sim_support mvhsi_metrology mvhsi_recon mvhsi_build_flags)
  target_compile_definitions(recon_realism PRIVATE MVHSI_BENCH_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                                   MVHSI_BENCH_BUILD_DIR="${PROJECT_BINARY_DIR}")
endif()
# Reports from the simulated rig (not timing benchmarks; they share the acceptance tests' render cache):
# recon_slope_report, the matched / filled shares and error percentiles of a dense reconstruction per surface
# slope (both boards with and without paper grain, the wound model); corner_bias_report,
# each view's corner location errors on the cylinder board and their share of its fitted diameter.
if(TARGET mvhsi_test_sim_support)
  foreach(report recon_slope_report corner_bias_report)
    add_executable(${report} ${report}.cpp)
    target_link_libraries(${report} PRIVATE mvhsi_test_sim_support mvhsi_metrology mvhsi_recon mvhsi_build_flags)
    target_compile_definitions(${report} PRIVATE MVHSI_BENCH_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                                 MVHSI_BENCH_BUILD_DIR="${PROJECT_BINARY_DIR}")
  endforeach()
endif()
