mvhsi_add_benchmark(bench_stereo SOURCES stereo_bench.cpp LIBS mvhsi_stereo)
