# The style gate of docs/conventions.md: the test command fails on an unformatted file (and, once every
# shipped file and function is within its size, on one over the limits). tools/check-style.sh does the work.
find_package(Git QUIET)
if(NOT EXISTS ${PROJECT_SOURCE_DIR}/.git OR NOT GIT_FOUND)
  message(WARNING "style gate: not a git checkout, the format check is not registered")
  return()
endif()
add_test(NAME Style.EveryCppFileIsFormatted
  COMMAND ${PROJECT_SOURCE_DIR}/tools/check-style.sh format ${PROJECT_SOURCE_DIR})
set_tests_properties(Style.EveryCppFileIsFormatted PROPERTIES LABELS unit TIMEOUT 300)
