# Fuzz targets of the parsers (docs/security.md, "Fuzzed parsers"): one <parser>_fuzz.cpp each, defining
# LLVMFuzzerTestOneInput, and a seed corpus in corpus/<parser>/ that also holds every input that once crashed.
# - ordinary build: each target is linked with replay_main.cpp and a ctest case replays its corpus
#   (fuzz.<parser>), so every CI run re-checks the seeds and the regressions;
# - MVHSI_FUZZ=ON (clang): real libFuzzer binaries, run by `make fuzz` (tools/run-fuzzers.sh).
set(mvhsi_fuzz_targets)
function(mvhsi_add_fuzzer name)
  cmake_parse_arguments(F "" "" "SOURCES;LIBS" ${ARGN})
  set(corpus ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name})
  if(MVHSI_FUZZ)
    add_executable(${name}_fuzz ${name}_fuzz.cpp fuzz_support.cpp ${F_SOURCES})
    target_link_options(${name}_fuzz PRIVATE -fsanitize=fuzzer)
  else()
    add_executable(${name}_fuzz ${name}_fuzz.cpp fuzz_support.cpp replay_main.cpp ${F_SOURCES})
    add_test(NAME fuzz.${name} COMMAND ${name}_fuzz ${corpus})
    set_tests_properties(fuzz.${name} PROPERTIES LABELS "unit;fuzz" TIMEOUT 120)
  endif()
  target_link_libraries(${name}_fuzz PRIVATE ${F_LIBS} mvhsi_build_flags)
  set(mvhsi_fuzz_targets ${mvhsi_fuzz_targets} ${name}_fuzz PARENT_SCOPE)
endfunction()

# The daemon's two parsers are compiled in directly rather than through mvhsi_daemon_core, so that the clang
# tree builds neither the sequencer, storage and controller nor their SQLite and gRPC dependencies.
mvhsi_add_fuzzer(daemon_config SOURCES ${PROJECT_SOURCE_DIR}/daemon/config/daemon_config.cpp
  LIBS mvhsi_drivers_rig mvhsi_capture)
mvhsi_add_fuzzer(protocol SOURCES ${PROJECT_SOURCE_DIR}/daemon/config/daemon_config.cpp
  ${PROJECT_SOURCE_DIR}/daemon/protocol/protocol_file.cpp LIBS mvhsi_drivers_rig mvhsi_capture)
mvhsi_add_fuzzer(calibration LIBS mvhsi_views mvhsi_calib)
mvhsi_add_fuzzer(envi_header LIBS mvhsi_spectral)
mvhsi_add_fuzzer(manifest LIBS mvhsi_capture)
mvhsi_add_fuzzer(results LIBS mvhsi_capture)
mvhsi_add_fuzzer(ply LIBS mvhsi_io)
mvhsi_add_fuzzer(tiff LIBS mvhsi_io)

# `cmake --build <dir> --target mvhsi_fuzzers` builds every target and only what they need.
add_custom_target(mvhsi_fuzzers DEPENDS ${mvhsi_fuzz_targets})
