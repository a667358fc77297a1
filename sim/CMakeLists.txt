# mvhsi_sim: the physically based simulated rig (docs/sim-rig.md). Depends only on core/base, the TIFF codec
# of core/io and the extinction table of core/spectral, never on core algorithms, so core bugs cannot be
# masked.
file(GLOB mvhsi_scene_files CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/scenes/*.yaml)
list(SORT mvhsi_scene_files)
set(MVHSI_SCENE_ENTRIES "")
foreach(f ${mvhsi_scene_files})
  file(READ ${f} content)
  get_filename_component(n ${f} NAME)
  string(APPEND MVHSI_SCENE_ENTRIES "    {\"${n}\", R\"mvhsiscene(${content})mvhsiscene\"},\n")
endforeach()
configure_file(scenes_data.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/scenes_data.cpp @ONLY)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${mvhsi_scene_files})

add_library(mvhsi_sim
  camera_model.cpp
  mirror_tube.cpp
  texture.cpp
  scene.cpp
  lighting.cpp
  rig.cpp
  spectral_model.cpp
  tissue_mc.cpp
  tissue_mc_table.cpp
  checker_coverage.cpp
  parallel.cpp
  variable_blur.cpp
  shading.cpp
  light_grid.cpp
  dslr_renderer.cpp
  params.cpp
  rig_config.cpp
  scene_library.cpp
  scene_builders/builder.cpp
  scene_builders/boards.cpp
  scene_builders/skin.cpp
  scene_builders/board_poses.cpp
  scene_builders/board_flat.cpp
  scene_builders/board_axial.cpp
  scene_builders/board_cylinder.cpp
  scene_builders/wound.cpp
  scene_builders/blood_phantom.cpp
  scene_builders/fingers.cpp
  spectral_renderer.cpp
  render_output.cpp
  ${CMAKE_CURRENT_BINARY_DIR}/scenes_data.cpp)
target_link_libraries(mvhsi_sim PUBLIC mvhsi_base mvhsi_spectral opencv_core opencv_imgproc Eigen3::Eigen
  nlohmann_json::nlohmann_json PRIVATE mvhsi_io yaml-cpp opencv_imgcodecs)
# The per-pixel loops are the hot path of every test and demo: optimise them fully even in RelWithDebInfo.
# -fno-math-errno: nothing here reads errno, and without it GCC cannot vectorise sqrt (TissueBand).
target_compile_options(mvhsi_sim PRIVATE -O3 -fno-math-errno)

# RigRenderer: the rig behind the spine's SceneRenderer seam (drivers/simulation), registered as "rig".
# drivers/ is added after sim/; the link is by name and resolved at generate time.
if(EXISTS ${PROJECT_SOURCE_DIR}/drivers/simulation/renderer_registry.cpp)
  add_library(mvhsi_sim_rig_renderer rig_renderer.cpp)
  target_link_libraries(mvhsi_sim_rig_renderer PUBLIC mvhsi_sim mvhsi_drivers_simulation)
endif()
