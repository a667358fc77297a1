# bench_recon: a full-resolution 5-view shot (rendered by the sim) → fused cloud + mesh, against OpenCV
# StereoBM on the same four rectified pairs in the same run.
if(TARGET mvhsi_sim)
  mvhsi_add_benchmark(bench_recon SOURCES recon_bench.cpp LIBS mvhsi_recon mvhsi_sim mvhsi_views opencv_calib3d)
endif()
