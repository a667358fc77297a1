# Tests mirror the source tree; every folder with a CMakeLists.txt is included.
file(GLOB_RECURSE test_lists RELATIVE ${CMAKE_CURRENT_SOURCE_DIR} CONFIGURE_DEPENDS */CMakeLists.txt)
list(SORT test_lists)
foreach(list_file ${test_lists})
  get_filename_component(dir ${list_file} DIRECTORY)
  add_subdirectory(${dir})
endforeach()
