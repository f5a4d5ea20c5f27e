# Driver tests. unit: loopback semantics and construction errors. veth: EthTransport on veth
# pairs and a bridge in network namespaces (root). can: CanTransport on vcan, natively or inside
# User-Mode Linux (tools/uml/run-can-tests.sh).
add_executable(test_drivers_unit loopback_test.cpp transport_errors_test.cpp can_message_test.cpp bus_spec_test.cpp)
target_link_libraries(test_drivers_unit PRIVATE vdc_transport vdc_eth vdc_can vdc_protocol GTest::gtest_main)
gtest_discover_tests(test_drivers_unit TEST_PREFIX "drivers." PROPERTIES LABELS unit)

add_executable(test_drivers_veth veth_test.cpp)
target_link_libraries(test_drivers_veth PRIVATE vdc_eth GTest::gtest_main)
gtest_discover_tests(test_drivers_veth TEST_PREFIX "drivers." PROPERTIES LABELS veth RUN_SERIAL TRUE)

add_executable(test_drivers_can can_test.cpp)
# vdc_protocol: the identifier scheme, filters and segmentation/reassembly (protocol/can.hpp).
target_link_libraries(test_drivers_can PRIVATE vdc_can vdc_protocol GTest::gtest_main)
target_compile_definitions(test_drivers_can PRIVATE VDC_MASTER_BIN="$<TARGET_FILE:vdc-master>"
                           VDCBUS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(test_drivers_can vdc-master)
target_include_directories(test_drivers_can PRIVATE ${PROJECT_SOURCE_DIR}/tests/common)
# One CTest test runs the whole gtest binary on vcan: natively when the host kernel has vcan,
# else inside UML; 77 (skipped) only when neither exists.
add_test(NAME drivers.can
         COMMAND ${PROJECT_SOURCE_DIR}/tools/uml/run-can-tests.sh $<TARGET_FILE:test_drivers_can>)
set_tests_properties(drivers.can PROPERTIES LABELS can SKIP_RETURN_CODE 77 TIMEOUT 180 RUN_SERIAL TRUE)

# Joint hardware chosen by URI (unit): the URI text, the scheme registry, sim: on a segment the
# test owns, the plugin ABI through the example plugin and two test plugins (one with modes
# chosen by ARGS, one without the entry), and vdc-moduled's exit codes for bad URIs.
foreach(_plugin test_plugin_modes test_plugin_no_entry)
  add_library(${_plugin} MODULE ${_plugin}.c)
  target_include_directories(${_plugin} PRIVATE ${PROJECT_SOURCE_DIR}/drivers/joint/include)
  set_target_properties(${_plugin} PROPERTIES C_STANDARD 11 C_VISIBILITY_PRESET hidden)
endforeach()
add_executable(test_drivers_joint joint_uri_test.cpp joint_factory_test.cpp plugin_joint_test.cpp
               moduled_joint_uri_test.cpp)
# vdc_joint_factory directly (an OBJECT library); the allocation counter for the no-allocation check.
target_link_libraries(test_drivers_joint PRIVATE vdc_joint_factory vdc_robot vdc_rt vdc_rt_allocation_counter
                      GTest::gtest_main)
target_compile_definitions(test_drivers_joint PRIVATE VDCBUS_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                           VDC_JOINT_EXAMPLE_PLUGIN="$<TARGET_FILE:vdc_joint_example>"
                           VDC_TEST_PLUGIN_MODES="$<TARGET_FILE:test_plugin_modes>"
                           VDC_TEST_PLUGIN_NO_ENTRY="$<TARGET_FILE:test_plugin_no_entry>"
                           VDC_MODULED_BIN="$<TARGET_FILE:vdc-moduled>")
add_dependencies(test_drivers_joint vdc_joint_example test_plugin_modes test_plugin_no_entry vdc-moduled)
gtest_discover_tests(test_drivers_joint TEST_PREFIX "drivers." PROPERTIES LABELS unit)

# The factory's own sources without the self-registering drivers: the message for a known
# scheme this program lacks, whichever drivers vdc_joint_factory has.
add_executable(test_drivers_joint_alone joint_not_built_test.cpp
               ${PROJECT_SOURCE_DIR}/drivers/joint/src/joint_factory.cpp
               ${PROJECT_SOURCE_DIR}/drivers/joint/src/joint_uri.cpp
               ${PROJECT_SOURCE_DIR}/drivers/joint/src/plugin_joint.cpp)
target_link_libraries(test_drivers_joint_alone PRIVATE vdc_joint vdc_core ${CMAKE_DL_LIBS} GTest::gtest_main)
gtest_discover_tests(test_drivers_joint_alone TEST_PREFIX "drivers." PROPERTIES LABELS unit)

# vdc-moduled with --joint plugin:... on a veth pair (root).
add_executable(test_drivers_plugin_veth plugin_daemon_veth_test.cpp)
target_link_libraries(test_drivers_plugin_veth PRIVATE vdc_eth vdc_protocol vdc_rt nlohmann_json::nlohmann_json
                      GTest::gtest_main)
target_compile_definitions(test_drivers_plugin_veth PRIVATE VDCBUS_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                           VDC_MODULED_BIN="$<TARGET_FILE:vdc-moduled>")
target_include_directories(test_drivers_plugin_veth PRIVATE ${PROJECT_SOURCE_DIR}/tests/common)
add_dependencies(test_drivers_plugin_veth vdc-moduled vdc_joint_example)
gtest_discover_tests(test_drivers_plugin_veth TEST_PREFIX "drivers." PROPERTIES LABELS veth RUN_SERIAL TRUE)
