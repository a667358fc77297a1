# `mvhsi`: the offline command-line front end of core/ and sim/. Each subcommand lives in its own
# cmd_<name>.cpp defining `void register_<name>(CLI::App& app)`; the list is generated from the file
# names so adding a subcommand touches no shared file.
file(GLOB mvhsi_cmd_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cmd_*.cpp)
list(SORT mvhsi_cmd_sources)
set(MVHSI_CMD_DECLS "")
set(MVHSI_CMD_CALLS "")
foreach(src ${mvhsi_cmd_sources})
  get_filename_component(name ${src} NAME_WE)
  string(REGEX REPLACE "^cmd_" "" name ${name})
  string(APPEND MVHSI_CMD_DECLS "void register_${name}(CLI::App& app);\n")
  string(APPEND MVHSI_CMD_CALLS "  register_${name}(app);\n")
endforeach()
configure_file(commands.inc.in ${CMAKE_CURRENT_BINARY_DIR}/commands.inc @ONLY)

add_executable(mvhsi main.cpp ${mvhsi_cmd_sources})
target_include_directories(mvhsi PRIVATE ${CMAKE_CURRENT_BINARY_DIR} ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(mvhsi PRIVATE mvhsi_build_flags CLI11::CLI11 nlohmann_json::nlohmann_json spdlog::spdlog)
# Link whichever core/sim libraries exist; subcommands use the ones they need.
foreach(lib mvhsi_base mvhsi_io mvhsi_calib mvhsi_views mvhsi_stereo mvhsi_recon mvhsi_metrology mvhsi_spectral
            mvhsi_oximetry mvhsi_registration mvhsi_fusion mvhsi_pipeline mvhsi_sim)
  if(TARGET ${lib})
    target_link_libraries(mvhsi PRIVATE ${lib})
  endif()
endforeach()
install(TARGETS mvhsi RUNTIME DESTINATION bin)
