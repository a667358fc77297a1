# Clients built from the .proto alone: Python (grpcio), its stubs made by the command docs/api.md gives, against
# a live mvhsid. mvhsictl is exercised by tests/integration.
if(EXISTS /usr/bin/python3 AND EXISTS /usr/bin/grpc_python_plugin)
  add_test(NAME python_client_from_proto
    COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/python_client_test.py
            --mvhsid $<TARGET_FILE:mvhsid> --source-dir ${PROJECT_SOURCE_DIR}
            --config ${CMAKE_CURRENT_SOURCE_DIR}/python-test-rig.yaml
            --workdir ${CMAKE_CURRENT_BINARY_DIR}/python-client-work)
  set_tests_properties(python_client_from_proto PROPERTIES LABELS integration TIMEOUT 90)
endif()
