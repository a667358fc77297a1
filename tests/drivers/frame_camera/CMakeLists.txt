# The frame-camera backends on real hardware: V4L2 through its fake node, Aravis' pieces on their own, and
# (label integration) the Aravis backend against arv-fake-gv-camera-0.8 on loopback.
set(_v4l2_tests v4l2_device_fake_test.cpp)
set(_aravis_unit_tests)
if(ARAVIS_FOUND)
  set(_aravis_unit_tests aravis_block_id_test.cpp aravis_pixels_test.cpp)
endif()
mvhsi_add_gtest(test_drivers_frame_camera
  SOURCES ${_v4l2_tests} ${_aravis_unit_tests}
  LIBS mvhsi_drivers_frame_camera mvhsi_drivers_v4l2_device_fake)
