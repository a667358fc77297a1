# systemd/mvhsid.service: `systemd-analyze security` exposure ≤ 2.0 (skipped where systemd-analyze or its
# --offline mode is missing).
add_test(NAME systemd_unit_security
  COMMAND ${PROJECT_SOURCE_DIR}/systemd/check_security.sh ${PROJECT_SOURCE_DIR}/systemd/mvhsid.service 2.0)
set_tests_properties(systemd_unit_security PROPERTIES LABELS unit SKIP_RETURN_CODE 77 TIMEOUT 60)
