# The style gate of docs/conventions.md: the test command fails on an unformatted file, a shipped source file
# over 600 lines or a shipped function over 150. tools/check-style.sh does the work.
find_package(Git QUIET)
if(NOT EXISTS ${PROJECT_SOURCE_DIR}/.git OR NOT GIT_FOUND)
  message(WARNING "style gate: not a git checkout, the format and size checks are not registered")
  return()
endif()
add_test(NAME Style.EveryCppFileIsFormatted
  COMMAND ${PROJECT_SOURCE_DIR}/tools/check-style.sh format ${PROJECT_SOURCE_DIR})
add_test(NAME Style.NoShippedFileOrFunctionOverItsSize
  COMMAND ${PROJECT_SOURCE_DIR}/tools/check-style.sh size ${PROJECT_SOURCE_DIR})
set_tests_properties(Style.EveryCppFileIsFormatted Style.NoShippedFileOrFunctionOverItsSize
  PROPERTIES LABELS unit TIMEOUT 300)
