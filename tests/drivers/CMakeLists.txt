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
