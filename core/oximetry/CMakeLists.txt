# StO2 from reflectance cubes: wide-gap second-derivative and direct unmixing (docs/oximetry.md).
add_library(mvhsi_oximetry oximetry.cpp oximetry_maps.cpp tissue_map.cpp oximetry_run.cpp calibration.cpp)
target_link_libraries(mvhsi_oximetry PUBLIC mvhsi_spectral mvhsi_sto2_render Eigen3::Eigen opencv_core
  nlohmann_json::nlohmann_json PRIVATE opencv_imgproc opencv_imgcodecs PkgConfig::CAIRO)
# StO2 pictures (viridis, colour bar, 3-D snapshots): OpenCV and cairo only, no spectral code, so
# mvhsictl's protocol report can draw its snapshots with the same colours as the daemon's maps.
add_library(mvhsi_sto2_render render.cpp surface_snapshot.cpp)
target_link_libraries(mvhsi_sto2_render PUBLIC mvhsi_build_flags opencv_core PRIVATE opencv_imgproc fmt::fmt
  PkgConfig::CAIRO)
# Occlusion kinetics of StO2 time series, per region and per vertex (no image dependencies: mvhsictl's
# protocol report links it).
add_library(mvhsi_kinetics kinetics.cpp vertex_kinetics.cpp)
target_link_libraries(mvhsi_kinetics PUBLIC mvhsi_build_flags nlohmann_json::nlohmann_json)

# The per-pixel loop is written for the vectoriser; -O2's "very cheap" cost model refuses most of its loops, and
# errno-setting sqrt and trapping-math conditionals would keep branches in them (the code never reads errno or
# FP exception flags).
set_source_files_properties(oximetry_maps.cpp PROPERTIES COMPILE_OPTIONS "-O3;-fno-math-errno;-fno-trapping-math")
