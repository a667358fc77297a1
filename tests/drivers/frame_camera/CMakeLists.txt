# The frame-camera backends on real hardware: V4L2 through its fake node, Aravis' pieces on their own, and
# (label integration) the Aravis backend against arv-fake-gv-camera-0.8 on loopback.
set(_v4l2_tests mono_pixels_test.cpp v4l2_device_fake_test.cpp v4l2_frame_camera_test.cpp)
set(_aravis_unit_tests)
if(ARAVIS_FOUND)
  set(_aravis_unit_tests aravis_block_id_test.cpp aravis_session_test.cpp aravis_frame_camera_fake_test.cpp)
endif()
mvhsi_add_gtest(test_drivers_frame_camera
  SOURCES ${_v4l2_tests} ${_aravis_unit_tests}
  LIBS mvhsi_drivers_frame_camera mvhsi_drivers_v4l2_device_fake)
# The example configs and the rig-config errors (needs the rig, hence the renderers).
mvhsi_add_gtest(test_drivers_frame_camera_config SOURCES frame_camera_config_test.cpp LIBS mvhsi_drivers_rig)

if(ARAVIS_FOUND)
  find_program(MVHSI_ARV_FAKE_GV_CAMERA arv-fake-gv-camera-0.8)
  if(MVHSI_ARV_FAKE_GV_CAMERA)
    mvhsi_add_gtest(test_drivers_frame_camera_aravis_gv
      SOURCES aravis_gv_integration_test.cpp
      LIBS mvhsi_drivers_frame_camera
      LABELS integration TIMEOUT 90 RESOURCE_LOCK aravis_fake_gv_camera)
    target_compile_definitions(test_drivers_frame_camera_aravis_gv PRIVATE
      ARV_FAKE_GV_CAMERA_PATH="${MVHSI_ARV_FAKE_GV_CAMERA}")
  else()
    message(WARNING "arv-fake-gv-camera-0.8 not found (package aravis-tools): the Aravis integration tests are "
                    "not built")
  endif()
endif()
