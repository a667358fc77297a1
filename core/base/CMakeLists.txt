string(TIMESTAMP MVHSI_BUILD_DATE "%Y-%m-%d" UTC)
configure_file(version.h.in ${PROJECT_BINARY_DIR}/generated/mvhsi/version.h @ONLY)

# The git revision is looked up at every build (cmake/MvhsiGitRevision.cmake), not frozen at configure time.
set(MVHSI_GIT_REVISION_SOURCE ${PROJECT_BINARY_DIR}/generated/mvhsi/git_revision.cpp)
add_custom_target(mvhsi_git_revision
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DOUTPUT=${MVHSI_GIT_REVISION_SOURCE}
          -P ${PROJECT_SOURCE_DIR}/cmake/MvhsiGitRevision.cmake
  BYPRODUCTS ${MVHSI_GIT_REVISION_SOURCE}
  COMMENT "git revision" VERBATIM)

add_library(mvhsi_base clock.cpp atomic_file.cpp sha256.cpp hash_chain.cpp ${MVHSI_GIT_REVISION_SOURCE})
add_dependencies(mvhsi_base mvhsi_git_revision)
target_link_libraries(mvhsi_base PUBLIC mvhsi_build_flags absl::status absl::statusor fmt::fmt
  PRIVATE OpenSSL::Crypto)
