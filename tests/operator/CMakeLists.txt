# The operator tools against real parts: vdc-scan and vdc-ctl on a veth pair with vdc-moduled
# (label veth), and beside a running vdc-hil arm with the master's status socket (label hil);
# the station's pure rules (label unit). Need root for the veth and hil ones.
find_package(nlohmann_json 3 REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(SODIUM REQUIRED IMPORTED_TARGET libsodium)

add_executable(test_operator_unit station_rules_test.cpp)
target_link_libraries(test_operator_unit PRIVATE vdc_station GTest::gtest_main)
gtest_discover_tests(test_operator_unit TEST_PREFIX "operator." PROPERTIES LABELS unit)

add_executable(test_operator_veth operator_veth_test.cpp)
target_link_libraries(test_operator_veth PRIVATE vdc_eth vdc_protocol vdc_rt nlohmann_json::nlohmann_json
                      PkgConfig::SODIUM GTest::gtest_main)
target_include_directories(test_operator_veth PRIVATE ${PROJECT_SOURCE_DIR}/tests/common)
target_compile_definitions(test_operator_veth PRIVATE VDCBUS_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                           VDC_MODULED_BIN="$<TARGET_FILE:vdc-moduled>" VDC_SCAN_BIN="$<TARGET_FILE:vdc-scan>"
                           VDC_CTL_BIN="$<TARGET_FILE:vdc-ctl>")
add_dependencies(test_operator_veth vdc-moduled vdc-scan vdc-ctl vdc_joint_example)
gtest_discover_tests(test_operator_veth TEST_PREFIX "operator." PROPERTIES LABELS veth RUN_SERIAL TRUE)

add_executable(test_operator_hil operator_hil_test.cpp)
target_link_libraries(test_operator_hil PRIVATE nlohmann_json::nlohmann_json GTest::gtest_main)
target_include_directories(test_operator_hil PRIVATE ${PROJECT_SOURCE_DIR}/tests/common)
target_compile_definitions(test_operator_hil PRIVATE VDC_HIL_BIN="$<TARGET_FILE:vdc-hil>"
                           VDC_SCAN_BIN="$<TARGET_FILE:vdc-scan>" VDC_CTL_BIN="$<TARGET_FILE:vdc-ctl>")
add_dependencies(test_operator_hil vdc-hil vdc-master vdc-moduled vdc-sim-arm vdc-scan vdc-ctl)
gtest_discover_tests(test_operator_hil TEST_PREFIX "operator." PROPERTIES LABELS hil RUN_SERIAL TRUE)

# The same tools on CAN: one CTest test runs the binary on vcan, natively or inside UML.
add_executable(test_operator_can operator_can_test.cpp)
target_link_libraries(test_operator_can PRIVATE vdc_eth vdc_protocol vdc_rt nlohmann_json::nlohmann_json PkgConfig::SODIUM
                      GTest::gtest_main)
target_include_directories(test_operator_can PRIVATE ${PROJECT_SOURCE_DIR}/tests/common)
target_compile_definitions(test_operator_can PRIVATE VDCBUS_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                           VDC_MODULED_BIN="$<TARGET_FILE:vdc-moduled>" VDC_SCAN_BIN="$<TARGET_FILE:vdc-scan>"
                           VDC_CTL_BIN="$<TARGET_FILE:vdc-ctl>")
add_dependencies(test_operator_can vdc-moduled vdc-scan vdc-ctl vdc_joint_example)
add_test(NAME operator.can COMMAND ${PROJECT_SOURCE_DIR}/tools/uml/run-can-tests.sh $<TARGET_FILE:test_operator_can>)
set_tests_properties(operator.can PROPERTIES LABELS can SKIP_RETURN_CODE 77 TIMEOUT 180 RUN_SERIAL TRUE)
