find_package(PkgConfig REQUIRED)
pkg_check_modules(SODIUM_T REQUIRED IMPORTED_TARGET libsodium)
add_executable(test_module_daemon module_node_test.cpp state_machine_test.cpp)
target_link_libraries(test_module_daemon PRIVATE vdc_module_node vdc_robot vdc_rt_allocation_counter
                      PkgConfig::SODIUM_T GTest::gtest_main)
target_include_directories(test_module_daemon PRIVATE ${PROJECT_SOURCE_DIR}/tests/common)
target_compile_definitions(test_module_daemon PRIVATE VDCBUS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gtest_discover_tests(test_module_daemon PROPERTIES LABELS unit)

# The daemon as a process on a veth pair (root).
find_package(nlohmann_json 3 REQUIRED)
add_executable(test_module_daemon_veth daemon_veth_test.cpp)
target_link_libraries(test_module_daemon_veth PRIVATE vdc_eth vdc_joint vdc_protocol vdc_robot
                      nlohmann_json::nlohmann_json GTest::gtest_main)
target_compile_definitions(test_module_daemon_veth PRIVATE VDCBUS_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                           VDC_MODULED_BIN="$<TARGET_FILE:vdc-moduled>")
target_include_directories(test_module_daemon_veth PRIVATE ${PROJECT_SOURCE_DIR}/tests/common)
add_dependencies(test_module_daemon_veth vdc-moduled)
gtest_discover_tests(test_module_daemon_veth PROPERTIES LABELS veth)

# ModuleHost: several nodes on one RT thread, sockets in their own namespaces (root).
add_executable(test_module_host_veth module_host_veth_test.cpp)
target_include_directories(test_module_host_veth PRIVATE ${PROJECT_SOURCE_DIR}/tests/drivers)
target_link_libraries(test_module_host_veth PRIVATE vdc_module_host vdc_eth vdc_joint vdc_robot vdc_protocol
                      vdc_rt_allocation_counter GTest::gtest_main)
target_compile_definitions(test_module_host_veth PRIVATE VDCBUS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gtest_discover_tests(test_module_host_veth PROPERTIES LABELS veth RUN_SERIAL TRUE)
