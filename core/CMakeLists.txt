# The core library: one target per module (mvhsi_<module>), each in its own folder.
# base comes first; every other module may depend on it and on modules listed before it.
foreach(module base capture io calib views stereo recon metrology spectral oximetry registration fusion pipeline)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${module}/CMakeLists.txt)
    add_subdirectory(${module})
  endif()
endforeach()
