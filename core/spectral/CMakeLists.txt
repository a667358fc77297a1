# The Prahl table is embedded at build time so no program depends on finding a data file at run time.
file(READ ${CMAKE_CURRENT_SOURCE_DIR}/data/hemoglobin_extinction_prahl.csv MVHSI_PRAHL_CSV)
configure_file(extinction_data.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/extinction_data.cpp @ONLY)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS data/hemoglobin_extinction_prahl.csv)

# Extinction table, spectral cube, reflectance calibration, ENVI / TIFF / capture-directory I/O.
add_library(mvhsi_spectral extinction.cpp ${CMAKE_CURRENT_BINARY_DIR}/extinction_data.cpp
  cube.cpp reflectance.cpp envi.cpp envi_header.cpp envi_text.cpp tiff_cube.cpp capture_cube.cpp)
target_link_libraries(mvhsi_spectral PUBLIC mvhsi_base mvhsi_capture mvhsi_io opencv_core
  PRIVATE nlohmann_json::nlohmann_json)
# calibrateRow is written for the vectoriser (see core/oximetry/CMakeLists.txt for why these flags).
set_source_files_properties(reflectance.cpp PROPERTIES COMPILE_OPTIONS "-O3;-fno-math-errno;-fno-trapping-math")
