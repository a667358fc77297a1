# Google Benchmark programs, one folder per area (bench/stereo, bench/daemon, …). `make bench` runs them all
# (tools/run-benchmarks.sh) and writes JSON results to build/bench-results/.
file(GLOB_RECURSE bench_lists RELATIVE ${CMAKE_CURRENT_SOURCE_DIR} CONFIGURE_DEPENDS */CMakeLists.txt)
list(SORT bench_lists)
foreach(list_file ${bench_lists})
  get_filename_component(dir ${list_file} DIRECTORY)
  add_subdirectory(${dir})
endforeach()
get_property(all_benchmarks GLOBAL PROPERTY MVHSI_BENCHMARKS)
add_custom_target(benchmarks DEPENDS ${all_benchmarks})
file(GENERATE OUTPUT ${PROJECT_BINARY_DIR}/benchmarks.txt
     CONTENT "$<JOIN:$<TARGET_FILE:$<JOIN:${all_benchmarks},>,$<TARGET_FILE:>>,\n>\n")
