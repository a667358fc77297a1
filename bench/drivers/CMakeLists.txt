# aravis_fake_report: frames per second, lost frames and reconnect time of the Aravis backend against
# arv-fake-gv-camera-0.8 (a report for docs/drivers/aravis.md, not a timing benchmark).
if(ARAVIS_FOUND)
  find_program(MVHSI_ARV_FAKE_GV_CAMERA arv-fake-gv-camera-0.8)
  if(MVHSI_ARV_FAKE_GV_CAMERA)
    add_executable(aravis_fake_report aravis_fake_report.cpp)
    target_link_libraries(aravis_fake_report PRIVATE mvhsi_drivers_frame_camera mvhsi_build_flags)
    target_compile_definitions(aravis_fake_report PRIVATE ARV_FAKE_GV_CAMERA_PATH="${MVHSI_ARV_FAKE_GV_CAMERA}")
  endif()
endif()
