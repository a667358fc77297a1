# mvhsi_add_gtest(NAME SOURCES <files…> LIBS <targets…> [LABELS <labels…>] [TIMEOUT <s>] [RESOURCE_LOCK <r>])
# One GoogleTest executable; each TEST becomes its own ctest entry (discovered when ctest runs, so building
# never executes test binaries). Default label "unit"; use "integration" for multi-process tests.
# RESOURCE_LOCK serialises the tests that share one resource (a fixed UDP port, a device) under ctest -j.
# Tests find the tree through $MVHSI_SOURCE_DIR and $MVHSI_BUILD_DIR, set by tests/support/test_main.cpp.
function(mvhsi_add_gtest name)
  cmake_parse_arguments(T "" "TIMEOUT;RESOURCE_LOCK" "SOURCES;LIBS;LABELS" ${ARGN})
  if(NOT T_LABELS)
    set(T_LABELS unit)
  endif()
  if(NOT T_TIMEOUT)
    set(T_TIMEOUT 120)
  endif()
  set(_lock)
  if(T_RESOURCE_LOCK)
    set(_lock RESOURCE_LOCK ${T_RESOURCE_LOCK})
  endif()
  add_executable(${name} ${T_SOURCES} ${PROJECT_SOURCE_DIR}/tests/support/test_main.cpp)
  target_link_libraries(${name} PRIVATE ${T_LIBS} GTest::gmock GTest::gtest mvhsi_build_flags)
  target_compile_definitions(${name} PRIVATE MVHSI_TEST_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                             MVHSI_TEST_BUILD_DIR="${PROJECT_BINARY_DIR}")
  gtest_discover_tests(${name} DISCOVERY_MODE PRE_TEST DISCOVERY_TIMEOUT 60
    WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}
    PROPERTIES LABELS "${T_LABELS}" TIMEOUT ${T_TIMEOUT} ${_lock})
endfunction()

# mvhsi_add_benchmark(NAME SOURCES <files…> LIBS <targets…>): a Google Benchmark program under bench/.
function(mvhsi_add_benchmark name)
  cmake_parse_arguments(B "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${B_SOURCES})
  target_link_libraries(${name} PRIVATE ${B_LIBS} benchmark::benchmark mvhsi_build_flags)
  set_property(GLOBAL APPEND PROPERTY MVHSI_BENCHMARKS ${name})
endfunction()
