# SPDX-License-Identifier: Apache-2.0
cmake_minimum_required(VERSION 3.25)
project(mvhsi VERSION 0.1.0 DESCRIPTION "Multiview hyperspectral imaging" LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

option(MVHSI_SANITIZE "Build with AddressSanitizer + UndefinedBehaviorSanitizer" OFF)
# ThreadSanitizer for the daemon's concurrency tests (`make test-tsan`); it cannot be combined with ASan.
option(MVHSI_TSAN "Build with ThreadSanitizer" OFF)
option(MVHSI_WERROR "Treat warnings as errors" OFF)
option(MVHSI_BUILD_TESTS "Build the test suite" ON)
option(MVHSI_BUILD_BENCHMARKS "Build the Google Benchmark programs" ON)
# libFuzzer binaries of the parsers (tests/fuzz, docs/security.md); clang only. Everything is compiled with
# coverage instrumentation and ASan + UBSan so that the fuzzer sees the parsers' branches and their faults.
option(MVHSI_FUZZ "Build the parser fuzz targets as libFuzzer binaries (clang)" OFF)

list(APPEND CMAKE_MODULE_PATH "${CMAKE_CURRENT_SOURCE_DIR}/cmake")
include(MvhsiDependencies)
include(MvhsiHelpers)

# Every target of ours links this: warnings on, sanitizers when asked.
add_library(mvhsi_build_flags INTERFACE)
target_compile_options(mvhsi_build_flags INTERFACE -Wall -Wextra -Wpedantic
  $<$<BOOL:${MVHSI_WERROR}>:-Werror>)
if(MVHSI_SANITIZE)
  target_compile_options(mvhsi_build_flags INTERFACE -fsanitize=address,undefined -fno-omit-frame-pointer
    -fno-sanitize-recover=undefined)
  target_link_options(mvhsi_build_flags INTERFACE -fsanitize=address,undefined)
endif()
if(MVHSI_TSAN)
  if(MVHSI_SANITIZE)
    message(FATAL_ERROR "MVHSI_TSAN and MVHSI_SANITIZE (ASan) cannot be combined: use two build trees")
  endif()
  target_compile_options(mvhsi_build_flags INTERFACE -fsanitize=thread -fno-omit-frame-pointer)
  target_link_options(mvhsi_build_flags INTERFACE -fsanitize=thread)
endif()
if(MVHSI_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "MVHSI_FUZZ needs clang (libFuzzer): configure with -DCMAKE_CXX_COMPILER=clang++ "
                        "-DCMAKE_C_COMPILER=clang, or run `make fuzz`")
  endif()
  target_compile_options(mvhsi_build_flags INTERFACE -fsanitize=fuzzer-no-link,address,undefined
    -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  target_link_options(mvhsi_build_flags INTERFACE -fsanitize=address,undefined)
endif()
# Headers are included from the repository root: #include "drivers/frame_camera/frame_camera.h".
target_include_directories(mvhsi_build_flags INTERFACE ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/generated)

if(MVHSI_BUILD_TESTS)
  enable_testing()
endif()

# Modules, in dependency order. A folder that does not exist yet is skipped so the tree builds at every stage.
foreach(dir proto core sim drivers daemon clients tools tests bench)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    if((dir STREQUAL "tests" AND NOT MVHSI_BUILD_TESTS) OR (dir STREQUAL "bench" AND NOT MVHSI_BUILD_BENCHMARKS))
      continue()
    endif()
    add_subdirectory(${dir})
  endif()
endforeach()

install(FILES systemd/mvhsid.service DESTINATION lib/systemd/system OPTIONAL)
install(FILES systemd/udev/70-mvhsi.rules DESTINATION lib/udev/rules.d OPTIONAL)
