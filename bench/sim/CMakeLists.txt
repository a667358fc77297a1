mvhsi_add_benchmark(bench_sim SOURCES sim_bench.cpp LIBS mvhsi_sim)
# Regenerates sim/tissue_mc_table.cpp (white Monte Carlo reflectance curve; a generator, not a benchmark).
add_executable(mc_reflectance_table mc_reflectance_table.cpp)
target_link_libraries(mc_reflectance_table PRIVATE mvhsi_sim mvhsi_build_flags)
