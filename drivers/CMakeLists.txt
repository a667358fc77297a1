# Device interfaces, their simulated backends and the rig factory. One library per device kind
# (mvhsi_drivers_<kind>: interface helpers + backends), mvhsi_drivers_simulation (SimWorld, renderers, fault
# injection) and mvhsi_drivers_rig (YAML rig config → devices). Real backends join their kind's library,
# each behind its pkg-config switch (ARAVIS_FOUND, GPHOTO2_FOUND, GPIODCXX_FOUND, LIBV4L2_FOUND).

add_library(mvhsi_drivers_common
  common/device.cpp common/device_base.cpp common/property.cpp common/spectrum.cpp)
target_link_libraries(mvhsi_drivers_common PUBLIC mvhsi_base mvhsi_build_flags fmt::fmt)

# The serial seam (drivers/transport): SerialPort over termios, the in-process fake, the line helper, and what
# the protocol simulators share (SerialDeviceSim, the pty host).
add_library(mvhsi_drivers_transport_serial
  transport/serial_link.cpp transport/termios_serial_port.cpp transport/fake_serial_port.cpp
  transport/serial_peer.cpp transport/serial_device_sim.cpp transport/pty_device_host.cpp
  transport/serial_backend.cpp transport/serial_session.cpp)
target_link_libraries(mvhsi_drivers_transport_serial PUBLIC mvhsi_drivers_common)

# Protocol simulators of the serial devices (VariSpec, Kurios, Cornerstone), for tests and trying mvhsid.
add_library(mvhsi_drivers_serial_sims
  tunable_filter/varispec_device_sim.cpp tunable_filter/kurios_device_sim.cpp
  light_source/cornerstone_device_sim.cpp)
target_link_libraries(mvhsi_drivers_serial_sims PUBLIC mvhsi_drivers_transport_serial)

add_library(mvhsi_drivers_simulation
  simulation/sim_world.cpp simulation/synthetic_renderer.cpp simulation/renderer_registry.cpp
  simulation/fault_injector.cpp simulation/disturbances.cpp)
target_link_libraries(mvhsi_drivers_simulation PUBLIC mvhsi_drivers_common opencv_core opencv_imgproc)

# Transport seams for GPIO, USB and gphoto2 (drivers/transport/): the interface and its in-process fake always,
# the wrapper of the real library behind its pkg-config switch (MVHSI_HAVE_<LIB> tells code which are built).
add_library(mvhsi_drivers_transport_gpio transport/gpio_chip.cpp transport/gpio_chip_fake.cpp)
target_link_libraries(mvhsi_drivers_transport_gpio PUBLIC mvhsi_base mvhsi_build_flags fmt::fmt)
if(GPIODCXX_FOUND)
  target_sources(mvhsi_drivers_transport_gpio PRIVATE transport/gpio_chip_gpiod.cpp)
  target_link_libraries(mvhsi_drivers_transport_gpio PUBLIC PkgConfig::GPIODCXX)
endif()
target_compile_definitions(mvhsi_drivers_transport_gpio PUBLIC MVHSI_HAVE_GPIOD=$<BOOL:${GPIODCXX_FOUND}>)

add_library(mvhsi_drivers_transport_usb transport/usb_device.cpp transport/usb_device_fake.cpp)
target_link_libraries(mvhsi_drivers_transport_usb PUBLIC mvhsi_base mvhsi_build_flags fmt::fmt)
if(LIBUSB_FOUND)
  target_sources(mvhsi_drivers_transport_usb PRIVATE transport/usb_device_libusb.cpp)
  target_link_libraries(mvhsi_drivers_transport_usb PUBLIC PkgConfig::LIBUSB)
endif()
target_compile_definitions(mvhsi_drivers_transport_usb PUBLIC MVHSI_HAVE_LIBUSB=$<BOOL:${LIBUSB_FOUND}>)

add_library(mvhsi_drivers_transport_gphoto2 transport/gphoto2_camera.cpp transport/gphoto2_camera_fake.cpp)
target_link_libraries(mvhsi_drivers_transport_gphoto2 PUBLIC mvhsi_base mvhsi_build_flags fmt::fmt)
if(GPHOTO2_FOUND)
  target_sources(mvhsi_drivers_transport_gphoto2 PRIVATE transport/gphoto2_camera_lib.cpp)
  target_link_libraries(mvhsi_drivers_transport_gphoto2 PUBLIC PkgConfig::GPHOTO2)
endif()
target_compile_definitions(mvhsi_drivers_transport_gphoto2 PUBLIC MVHSI_HAVE_GPHOTO2=$<BOOL:${GPHOTO2_FOUND}>)

add_library(mvhsi_drivers_still_camera still_camera/still_camera.cpp still_camera/sim_still_camera.cpp
  still_camera/gphoto2_widget_values.cpp
  still_camera/gphoto2_still_camera.cpp still_camera/gphoto2_still_capture.cpp)
target_link_libraries(mvhsi_drivers_still_camera PUBLIC mvhsi_drivers_simulation mvhsi_drivers_transport_gphoto2
  mvhsi_drivers_transport_usb opencv_imgcodecs)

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

add_library(mvhsi_drivers_tunable_filter tunable_filter/tunable_filter.cpp tunable_filter/sim_tunable_filter.cpp
  tunable_filter/lctf_state.cpp
  tunable_filter/varispec_protocol.cpp tunable_filter/varispec_tunable_filter.cpp
  tunable_filter/kurios_protocol.cpp tunable_filter/kurios_tunable_filter.cpp)
target_link_libraries(mvhsi_drivers_tunable_filter PUBLIC mvhsi_drivers_simulation mvhsi_drivers_transport_serial)

add_library(mvhsi_drivers_light_source
  light_source/sim_light.cpp light_source/sim_light_source.cpp light_source/sim_lamp.cpp
  light_source/broadband_lamp.cpp light_source/gpio_lamp.cpp light_source/manual_lamp.cpp
  light_source/cornerstone_protocol.cpp light_source/cornerstone_light_source.cpp)
target_link_libraries(mvhsi_drivers_light_source PUBLIC mvhsi_drivers_simulation mvhsi_drivers_transport_gpio
  mvhsi_drivers_transport_serial)

add_library(mvhsi_drivers_trigger trigger/sim_trigger.cpp trigger/gpiod_trigger.cpp)
target_link_libraries(mvhsi_drivers_trigger PUBLIC mvhsi_drivers_simulation mvhsi_drivers_transport_gpio)

add_library(mvhsi_drivers_rig
  rig/device_role.cpp rig/param_reader.cpp rig/rig.cpp rig/sim_backends.cpp rig/builtin_renderers.cpp
  rig/frame_camera_backends.cpp rig/gphoto2_gpio_backends.cpp rig/serial_backends.cpp)
target_link_libraries(mvhsi_drivers_rig PUBLIC
  mvhsi_drivers_still_camera mvhsi_drivers_frame_camera mvhsi_drivers_tunable_filter mvhsi_drivers_light_source
  mvhsi_drivers_trigger yaml-cpp)
# The physically based renderer (sim/, target mvhsi_sim_rig_renderer) is optional until it lands: evaluated at
# generate time, so the order in which sim/ and drivers/ are added does not matter.
set(_rig_renderer_exists "$<TARGET_EXISTS:mvhsi_sim_rig_renderer>")
target_compile_definitions(mvhsi_drivers_rig PRIVATE MVHSI_HAVE_RIG_RENDERER=${_rig_renderer_exists})
target_link_libraries(mvhsi_drivers_rig PUBLIC "$<${_rig_renderer_exists}:mvhsi_sim_rig_renderer>")
