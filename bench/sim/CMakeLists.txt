mvhsi_add_benchmark(bench_sim SOURCES sim_bench.cpp LIBS mvhsi_sim)
