# Device interfaces, their simulated backends and the rig factory. One library per device kind
# (mvhsi_drivers_<kind>: interface helpers + backends), mvhsi_drivers_simulation (SimWorld, renderers, fault
# injection) and mvhsi_drivers_rig (YAML rig config → devices). Real backends join their kind's library,
# each behind its pkg-config switch (ARAVIS_FOUND, GPHOTO2_FOUND, GPIODCXX_FOUND, LIBV4L2_FOUND).

add_library(mvhsi_drivers_common
  common/device.cpp common/device_base.cpp common/property.cpp common/spectrum.cpp)
target_link_libraries(mvhsi_drivers_common PUBLIC mvhsi_base mvhsi_build_flags fmt::fmt)

add_library(mvhsi_drivers_simulation
  simulation/sim_world.cpp simulation/synthetic_renderer.cpp simulation/renderer_registry.cpp
  simulation/fault_injector.cpp)
target_link_libraries(mvhsi_drivers_simulation PUBLIC mvhsi_drivers_common opencv_core opencv_imgproc)

add_library(mvhsi_drivers_still_camera still_camera/sim_still_camera.cpp)
target_link_libraries(mvhsi_drivers_still_camera PUBLIC mvhsi_drivers_simulation)

add_library(mvhsi_drivers_frame_camera frame_camera/frame_camera.cpp frame_camera/sim_frame_camera.cpp)
target_link_libraries(mvhsi_drivers_frame_camera PUBLIC mvhsi_drivers_simulation)
# Frame cameras on real hardware: V4L2 through its ioctl seam (kernel headers only, always built; the fake
# node is for tests) and GenICam cameras through Aravis when it was found.
add_library(mvhsi_drivers_v4l2_device transport/v4l2_device.cpp)
target_link_libraries(mvhsi_drivers_v4l2_device PUBLIC mvhsi_base mvhsi_build_flags fmt::fmt)
add_library(mvhsi_drivers_v4l2_device_fake transport/v4l2_device_fake.cpp)
target_link_libraries(mvhsi_drivers_v4l2_device_fake PUBLIC mvhsi_drivers_v4l2_device opencv_core)
target_sources(mvhsi_drivers_frame_camera PRIVATE
  frame_camera/frame_settings_properties.cpp frame_camera/mono_pixels.cpp frame_camera/v4l2_frame_camera.cpp)
target_link_libraries(mvhsi_drivers_frame_camera PUBLIC mvhsi_drivers_v4l2_device)
if(ARAVIS_FOUND)
  target_sources(mvhsi_drivers_frame_camera PRIVATE
    frame_camera/aravis_block_id.cpp frame_camera/aravis_error.cpp frame_camera/aravis_features.cpp
    frame_camera/aravis_frame_camera.cpp frame_camera/aravis_session.cpp frame_camera/aravis_settings.cpp
    frame_camera/aravis_stream.cpp)
  target_link_libraries(mvhsi_drivers_frame_camera PUBLIC PkgConfig::ARAVIS)
  target_compile_definitions(mvhsi_drivers_frame_camera PUBLIC MVHSI_HAVE_ARAVIS=1)
endif()

add_library(mvhsi_drivers_tunable_filter tunable_filter/tunable_filter.cpp tunable_filter/sim_tunable_filter.cpp)
target_link_libraries(mvhsi_drivers_tunable_filter PUBLIC mvhsi_drivers_simulation)

add_library(mvhsi_drivers_light_source
  light_source/sim_light.cpp light_source/sim_light_source.cpp light_source/sim_lamp.cpp)
target_link_libraries(mvhsi_drivers_light_source PUBLIC mvhsi_drivers_simulation)

add_library(mvhsi_drivers_trigger trigger/sim_trigger.cpp)
target_link_libraries(mvhsi_drivers_trigger PUBLIC mvhsi_drivers_simulation)

add_library(mvhsi_drivers_rig
  rig/device_role.cpp rig/param_reader.cpp rig/rig.cpp rig/sim_backends.cpp rig/builtin_renderers.cpp
  rig/frame_camera_backends.cpp)
target_link_libraries(mvhsi_drivers_rig PUBLIC
  mvhsi_drivers_still_camera mvhsi_drivers_frame_camera mvhsi_drivers_tunable_filter mvhsi_drivers_light_source
  mvhsi_drivers_trigger yaml-cpp)
# The physically based renderer (sim/, target mvhsi_sim_rig_renderer) is optional until it lands: evaluated at
# generate time, so the order in which sim/ and drivers/ are added does not matter.
set(_rig_renderer_exists "$<TARGET_EXISTS:mvhsi_sim_rig_renderer>")
target_compile_definitions(mvhsi_drivers_rig PRIVATE MVHSI_HAVE_RIG_RENDERER=${_rig_renderer_exists})
target_link_libraries(mvhsi_drivers_rig PUBLIC "$<${_rig_renderer_exists}:mvhsi_sim_rig_renderer>")
