# Fuzz targets of the parsers (docs/security.md, "Fuzzed parsers"): one <parser>_fuzz.cpp each, defining
# LLVMFuzzerTestOneInput, and a seed corpus in corpus/<parser>/ that also holds every input that once crashed.
# - ordinary build: each target is linked with replay_main.cpp and a ctest case replays its corpus and then
#   MVHSI_FUZZ_MUTATIONS mutants of it (fuzz.<parser>), so every CI run re-checks the seeds and the
#   regressions and tries inputs no one wrote;
# - MVHSI_FUZZ=ON (clang): real libFuzzer binaries, run by `make fuzz` (tools/run-fuzzers.sh).
set(mvhsi_fuzz_targets)
# Mutants each replay case also tries (tests/fuzz/mutator.h): a bounded, reproducible fuzz run in every CI.
set(MVHSI_FUZZ_MUTATIONS 10000 CACHE STRING "mutants per parser target in the fuzz.<target> ctest cases")
set(MVHSI_FUZZ_GRPC_MUTATIONS 1500 CACHE STRING "mutants in the fuzz.grpc_requests ctest case")
function(mvhsi_add_fuzzer name)
  cmake_parse_arguments(F "" "MUTATIONS" "SOURCES;LIBS" ${ARGN})
  if(NOT F_MUTATIONS)
    set(F_MUTATIONS ${MVHSI_FUZZ_MUTATIONS})
  endif()
  set(corpus ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name})
  if(MVHSI_FUZZ)
    add_executable(${name}_fuzz ${name}_fuzz.cpp fuzz_support.cpp ${F_SOURCES})
    target_link_options(${name}_fuzz PRIVATE -fsanitize=fuzzer)
  else()
    add_executable(${name}_fuzz ${name}_fuzz.cpp fuzz_support.cpp replay_main.cpp mutator.cpp ${F_SOURCES})
    add_test(NAME fuzz.${name} COMMAND ${name}_fuzz --mutations ${F_MUTATIONS}
      --last-input ${CMAKE_CURRENT_BINARY_DIR}/${name}.last-input ${corpus})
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
mvhsi_add_fuzzer(registration LIBS mvhsi_registration)
mvhsi_add_fuzzer(envi_header LIBS mvhsi_spectral)
mvhsi_add_fuzzer(manifest LIBS mvhsi_capture)
mvhsi_add_fuzzer(results LIBS mvhsi_capture)
mvhsi_add_fuzzer(ply LIBS mvhsi_io)
mvhsi_add_fuzzer(tiff LIBS mvhsi_io)

# The gRPC handlers against an in-process daemon (tests/fuzz/grpc): each input is a call over loopback, so
# its bounded run in ctest tries fewer mutants.
mvhsi_add_fuzzer(grpc_requests SOURCES grpc/rpc_table.cpp grpc/fuzz_daemon.cpp
  ${PROJECT_SOURCE_DIR}/tests/daemon/support/sim_daemon_core.cpp LIBS mvhsi_daemon_grpc
  MUTATIONS ${MVHSI_FUZZ_GRPC_MUTATIONS})
target_compile_definitions(grpc_requests_fuzz PRIVATE
  MVHSI_FAKE_PROCESSOR="${PROJECT_SOURCE_DIR}/tests/daemon/processing/fake_processor.sh")
if(NOT MVHSI_FUZZ)
  add_executable(grpc_requests_write_seeds grpc/write_seeds.cpp grpc/rpc_table.cpp)
  target_link_libraries(grpc_requests_write_seeds PRIVATE mvhsi_proto gRPC::grpc++ mvhsi_build_flags)
endif()

# `cmake --build <dir> --target mvhsi_fuzzers` builds every target and only what they need.
add_custom_target(mvhsi_fuzzers DEPENDS ${mvhsi_fuzz_targets})
