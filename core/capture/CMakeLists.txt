# mvhsi_capture: the capture directory's format (docs/capture-format.md): manifest.json and results.json, their
# types, writers and one reader each. Below both the daemon and the rest of the core.
add_library(mvhsi_capture types.cpp manifest.cpp manifest_reader.cpp results.cpp processed_files.cpp)
target_link_libraries(mvhsi_capture PUBLIC mvhsi_base nlohmann_json::nlohmann_json)
