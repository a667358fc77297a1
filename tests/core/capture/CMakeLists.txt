mvhsi_add_gtest(test_core_capture SOURCES types_test.cpp manifest_test.cpp results_test.cpp processed_files_test.cpp
  LIBS mvhsi_capture)
# The JSON Schemas of docs/schema/ accept the captures 0.1.0 wrote (tests/fixtures) and refuse broken ones
# (python3-jsonschema), and the simulator's renders. Captures the daemon takes now are validated by
# tests/integration.
if(EXISTS /usr/bin/python3)
  set(validate /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/validate_capture_files.py ${PROJECT_SOURCE_DIR}/docs/schema)
  add_test(NAME capture_schema_accepts_captures_of_0.1.0
    COMMAND ${validate} ${PROJECT_SOURCE_DIR}/tests/fixtures/captures-v0.1.0)
  add_test(NAME capture_schema_refuses_broken_files
    COMMAND ${validate} --expect-invalid ${CMAKE_CURRENT_SOURCE_DIR}/broken)
  set_tests_properties(capture_schema_accepts_captures_of_0.1.0 capture_schema_refuses_broken_files
    PROPERTIES LABELS unit TIMEOUT 60)
  if(TARGET mvhsi)
    add_test(NAME capture_schema_accepts_simulator_renders
      COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/validate_sim_render.sh $<TARGET_FILE:mvhsi>
              ${CMAKE_CURRENT_SOURCE_DIR}/validate_capture_files.py ${PROJECT_SOURCE_DIR}/docs/schema)
    set_tests_properties(capture_schema_accepts_simulator_renders PROPERTIES LABELS integration TIMEOUT 120)
  endif()
endif()
