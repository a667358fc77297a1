# Run at every build (not only at configure time) by core/base's mvhsi_git_revision target: writes the source
# holding `git describe` of the tree, touching it only when the revision changed, so a new commit relinks the
# programs (whose --version, capture manifests and result files then name the right revision) without
# recompiling anything else.
execute_process(COMMAND git -C "${SOURCE_DIR}" describe --always --dirty --tags
  OUTPUT_VARIABLE revision OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
if(NOT revision)
  set(revision unknown)  # not a git checkout (a source tarball) or no git installed
endif()
set(text "// Generated at build time by cmake/MvhsiGitRevision.cmake: do not edit.\n#include \"mvhsi/version.h\"\n\nnamespace mvhsi {\nconst char* gitRevision() { return \"${revision}\"; }\n}  // namespace mvhsi\n")
set(current "")
if(EXISTS "${OUTPUT}")
  file(READ "${OUTPUT}" current)
endif()
if(NOT current STREQUAL text)
  file(WRITE "${OUTPUT}" "${text}")
endif()
