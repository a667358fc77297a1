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

# Remote access: TLS with client certificates and tokens, certificates made by docs/security.md's openssl
# commands at test time, Python and mvhsictl with the same files, `mvhsi audit verify`.
if(EXISTS /usr/bin/python3 AND EXISTS /usr/bin/grpc_python_plugin AND EXISTS /usr/bin/openssl)
  add_test(NAME python_tls_client
    COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/python_tls_client_test.py
            --mvhsid $<TARGET_FILE:mvhsid> --mvhsictl $<TARGET_FILE:mvhsictl> --mvhsi $<TARGET_FILE:mvhsi>
            --source-dir ${PROJECT_SOURCE_DIR} --config ${CMAKE_CURRENT_SOURCE_DIR}/python-test-rig.yaml
            --workdir ${CMAKE_CURRENT_BINARY_DIR}/python-tls-client-work)
  set_tests_properties(python_tls_client PROPERTIES LABELS integration TIMEOUT 120)
endif()
