# End-to-end tests of the daemon: real mvhsid processes on loopback ports, the real mvhsictl client.
mvhsi_add_gtest(test_integration SOURCES daemon_e2e_test.cpp LIBS mvhsi_base nlohmann_json::nlohmann_json
  LABELS integration TIMEOUT 90)
mvhsi_add_gtest(test_protocol_integration SOURCES protocol_e2e_test.cpp
  LIBS mvhsi_base nlohmann_json::nlohmann_json LABELS integration TIMEOUT 120)
foreach(t test_integration test_protocol_integration)
  add_dependencies(${t} mvhsid mvhsictl)
  target_compile_definitions(${t} PRIVATE
    MVHSID_PATH="$<TARGET_FILE:mvhsid>" MVHSICTL_PATH="$<TARGET_FILE:mvhsictl>"
    MVHSI_TEST_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endforeach()

# The capture format across versions: the 0.1.0 fixture and fresh captures, with real processing
# (`mvhsi fuse`) and the JSON Schemas (python3-jsonschema).
mvhsi_add_gtest(test_integration_capture_format SOURCES capture_format_test.cpp
  LIBS mvhsi_base mvhsi_io nlohmann_json::nlohmann_json LABELS integration TIMEOUT 300)
add_dependencies(test_integration_capture_format mvhsid mvhsictl mvhsi)
target_compile_definitions(test_integration_capture_format PRIVATE
  MVHSID_PATH="$<TARGET_FILE:mvhsid>" MVHSICTL_PATH="$<TARGET_FILE:mvhsictl>")

# Faults against the real daemon: kill -9 at every step of a capture, SIGTERM during processing, a cancelled
# processing, a device
# timeout, corrupt frames (docs/storage.md, "Faults, each a test").
mvhsi_add_gtest(test_integration_faults SOURCES faults_e2e_test.cpp
  LIBS mvhsi_base nlohmann_json::nlohmann_json LABELS integration TIMEOUT 150)
add_dependencies(test_integration_faults mvhsid mvhsictl)
target_compile_definitions(test_integration_faults PRIVATE
  MVHSID_PATH="$<TARGET_FILE:mvhsid>" MVHSICTL_PATH="$<TARGET_FILE:mvhsictl>"
  MVHSI_TEST_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# A mixed rig against the real mvhsid: the Aravis backend on arv-fake-gv-camera-0.8 (loopback) as the CCD,
# the VariSpec backend on a pseudo-terminal served by its protocol simulator in the test process as the LCTF.
# One fake camera at a time: the resource lock of the Aravis integration tests.
if(ARAVIS_FOUND AND MVHSI_ARV_FAKE_GV_CAMERA)
  mvhsi_add_gtest(test_integration_mixed_rig SOURCES mixed_rig_e2e_test.cpp
    LIBS mvhsi_base mvhsi_io mvhsi_drivers_serial_sims nlohmann_json::nlohmann_json
    LABELS integration TIMEOUT 120 RESOURCE_LOCK aravis_fake_gv_camera)
  add_dependencies(test_integration_mixed_rig mvhsid mvhsictl)
  target_compile_definitions(test_integration_mixed_rig PRIVATE
    MVHSID_PATH="$<TARGET_FILE:mvhsid>" MVHSICTL_PATH="$<TARGET_FILE:mvhsictl>"
    ARV_FAKE_GV_CAMERA_PATH="${MVHSI_ARV_FAKE_GV_CAMERA}")
endif()

# The occlusion protocol's kinetics through real processing (`mvhsi fuse` on cube-only captures of the
# physically based finger_occlusion scene) against the scene's own StO2 course; ~3.5 min of wall time.
mvhsi_add_gtest(test_protocol_kinetics SOURCES protocol_kinetics_e2e_test.cpp
  LIBS mvhsi_base mvhsi_capture mvhsi_kinetics mvhsi_sim nlohmann_json::nlohmann_json LABELS integration slow TIMEOUT 540)
add_dependencies(test_protocol_kinetics mvhsid mvhsictl mvhsi)
target_compile_definitions(test_protocol_kinetics PRIVATE
  MVHSID_PATH="$<TARGET_FILE:mvhsid>" MVHSICTL_PATH="$<TARGET_FILE:mvhsictl>" MVHSI_PATH="$<TARGET_FILE:mvhsi>")
