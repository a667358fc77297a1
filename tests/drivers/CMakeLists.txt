# Driver interfaces, simulated backends, SimWorld/synthetic renderer and the rig config factory.
mvhsi_add_gtest(test_drivers
  SOURCES
    common/property_test.cpp common/spectrum_test.cpp common/device_base_test.cpp
    simulation/sim_device_test.cpp
    simulation/synthetic_renderer_test.cpp simulation/fault_injector_test.cpp
    frame_camera/sim_frame_camera_test.cpp still_camera/sim_still_camera_test.cpp
    tunable_filter/sim_tunable_filter_test.cpp light_source/sim_light_source_test.cpp
    trigger/sim_trigger_test.cpp rig/rig_config_test.cpp
  LIBS mvhsi_drivers_rig)
target_compile_definitions(test_drivers PRIVATE MVHSI_TEST_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# The gphoto2, GPIO and USB backends, their seams and fakes (the Directory Browse test uses the real
# libgphoto2 when built with it).
target_sources(test_drivers PRIVATE
  transport/usb_gpio_test.cpp trigger/gpiod_trigger_test.cpp
  light_source/gpio_lamp_test.cpp light_source/manual_lamp_test.cpp
  still_camera/gphoto2_widget_values_test.cpp still_camera/gphoto2_still_camera_test.cpp
  rig/gphoto2_gpio_config_test.cpp)
if(GPHOTO2_FOUND)
  target_sources(test_drivers PRIVATE transport/gphoto2_directory_test.cpp)
endif()

# Bench tests on real cameras and GPIO chips: skipped unless the device is named in the environment
# (tests/drivers/hardware/gphoto2_gpiod_bench_test.cpp says how).
if(GPHOTO2_FOUND AND GPIODCXX_FOUND)
  mvhsi_add_gtest(test_drivers_hardware SOURCES hardware/gphoto2_gpiod_bench_test.cpp LIBS mvhsi_drivers_rig
    LABELS hardware)
endif()

# The serial backends (VariSpec, Kurios, Cornerstone) and their transport, against the protocol simulators:
# in process on a VirtualClock, and through termios on a pseudo-terminal.
mvhsi_add_gtest(test_drivers_serial
  SOURCES
    transport/serial_link_test.cpp transport/termios_serial_port_test.cpp
    tunable_filter/varispec_protocol_test.cpp tunable_filter/varispec_tunable_filter_test.cpp
    tunable_filter/varispec_pty_test.cpp tunable_filter/kurios_protocol_test.cpp
    tunable_filter/kurios_tunable_filter_test.cpp tunable_filter/lctf_state_test.cpp
    light_source/cornerstone_protocol_test.cpp light_source/cornerstone_light_source_test.cpp
    rig/serial_rig_config_test.cpp
  LIBS mvhsi_drivers_rig mvhsi_drivers_serial_sims)
