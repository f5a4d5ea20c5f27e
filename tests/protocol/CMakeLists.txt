# Protocol codec tests (pure: label unit). golden_test reads docs/protocol.md's hex examples.
add_executable(test_protocol
  crc_test.cpp cyclic_test.cpp errors_test.cpp management_test.cpp can_test.cpp golden_test.cpp budget_test.cpp
  view_decode_test.cpp auth_test.cpp)
target_link_libraries(test_protocol PRIVATE vdc_protocol GTest::gtest_main)
target_compile_definitions(test_protocol PRIVATE VDCBUS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gtest_discover_tests(test_protocol PROPERTIES LABELS unit)

if(TARGET vdc-budget)
  add_executable(test_vdc_budget_cli budget_cli_test.cpp)
  target_link_libraries(test_vdc_budget_cli PRIVATE vdc_protocol GTest::gtest_main)
  target_compile_definitions(test_vdc_budget_cli PRIVATE VDC_BUDGET_BIN="$<TARGET_FILE:vdc-budget>")
  add_dependencies(test_vdc_budget_cli vdc-budget)
  gtest_discover_tests(test_vdc_budget_cli PROPERTIES LABELS unit)
endif()
