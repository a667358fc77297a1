string(TIMESTAMP MVHSI_BUILD_DATE "%Y-%m-%d" UTC)
execute_process(COMMAND git -C ${PROJECT_SOURCE_DIR} describe --always --dirty --tags
  OUTPUT_VARIABLE MVHSI_GIT_REVISION OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
if(NOT MVHSI_GIT_REVISION)
  set(MVHSI_GIT_REVISION unknown)
endif()
configure_file(version.h.in ${PROJECT_BINARY_DIR}/generated/mvhsi/version.h @ONLY)

add_library(mvhsi_base clock.cpp atomic_file.cpp sha256.cpp)
target_link_libraries(mvhsi_base PUBLIC mvhsi_build_flags absl::status absl::statusor fmt::fmt
  PRIVATE OpenSSL::Crypto)
