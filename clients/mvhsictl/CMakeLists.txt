# mvhsictl: one subcommand per cmd_<name>.cpp, defining `void register_<name>(CLI::App&, Session&)`; the list
# is generated from the file names (as tools/mvhsi does), so adding a subcommand touches no shared file.
file(GLOB mvhsictl_cmd_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cmd_*.cpp)
list(SORT mvhsictl_cmd_sources)
set(MVHSICTL_CMD_DECLS "")
set(MVHSICTL_CMD_CALLS "")
foreach(src ${mvhsictl_cmd_sources})
  get_filename_component(name ${src} NAME_WE)
  string(REGEX REPLACE "^cmd_" "" name ${name})
  string(APPEND MVHSICTL_CMD_DECLS "void register_${name}(CLI::App& app, Session& session);\n")
  string(APPEND MVHSICTL_CMD_CALLS "  register_${name}(app, session);\n")
endforeach()
configure_file(commands.inc.in ${CMAKE_CURRENT_BINARY_DIR}/commands.inc @ONLY)

# The run report, built from documents and downloaded surfaces alone (no RPC), so tests link it directly.
# Beyond mvhsi_proto it uses three small core libraries: the kinetics, the StO2 pictures (OpenCV and cairo, no
# spectral code) and the PLY reader, so the report's figures and colours are the daemon's.
add_library(mvhsictl_report STATIC protocol_report.cpp protocol_surfaces.cpp)
target_include_directories(mvhsictl_report PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(mvhsictl_report PUBLIC mvhsi_kinetics mvhsi_sto2_render mvhsi_io fmt::fmt
  nlohmann_json::nlohmann_json mvhsi_build_flags PRIVATE opencv_imgcodecs)

add_executable(mvhsictl main.cpp client.cpp access.cpp output.cpp follow_events.cpp protocol_follow.cpp download.cpp
  ${mvhsictl_cmd_sources})
target_include_directories(mvhsictl PRIVATE ${CMAKE_CURRENT_BINARY_DIR} ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(mvhsictl PRIVATE mvhsi_proto mvhsictl_report CLI11::CLI11 OpenSSL::Crypto fmt::fmt
  nlohmann_json::nlohmann_json mvhsi_build_flags)
install(TARGETS mvhsictl RUNTIME DESTINATION bin)
