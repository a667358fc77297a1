mvhsi_add_benchmark(bench_oximetry SOURCES oximetry_bench.cpp LIBS mvhsi_oximetry)
# Accuracy tables for docs/oximetry.md (a report, not a timing benchmark; built with the benchmarks).
add_executable(oximetry_accuracy oximetry_accuracy.cpp)
target_link_libraries(oximetry_accuracy PRIVATE mvhsi_oximetry mvhsi_build_flags)
if(TARGET mvhsi_test_skin_patches)
  target_link_libraries(oximetry_accuracy PRIVATE mvhsi_test_skin_patches)
  target_compile_definitions(oximetry_accuracy PRIVATE MVHSI_ACCURACY_WITH_TISSUE)
endif()
# Noise against resolution of the regularised StO2 map on the simulated wound model (docs/oximetry.md §3.6).
if(TARGET mvhsi_test_sto2_scene)
  add_executable(sto2_map_report sto2_map_report.cpp)
  target_link_libraries(sto2_map_report PRIVATE mvhsi_test_sto2_scene mvhsi_oximetry mvhsi_build_flags)
endif()
