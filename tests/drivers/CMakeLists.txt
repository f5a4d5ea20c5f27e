# Driver tests. unit: loopback semantics and construction errors. veth: EthTransport on veth
# pairs and a bridge in network namespaces (root). can: CanTransport on vcan, natively or inside
# User-Mode Linux (tools/uml/run-can-tests.sh).
add_executable(test_drivers_unit loopback_test.cpp transport_errors_test.cpp)
target_link_libraries(test_drivers_unit PRIVATE vdc_transport vdc_eth vdc_can GTest::gtest_main)
gtest_discover_tests(test_drivers_unit TEST_PREFIX "drivers." PROPERTIES LABELS unit)

add_executable(test_drivers_veth veth_test.cpp)
target_link_libraries(test_drivers_veth PRIVATE vdc_eth GTest::gtest_main)
gtest_discover_tests(test_drivers_veth TEST_PREFIX "drivers." PROPERTIES LABELS veth RUN_SERIAL TRUE)

add_executable(test_drivers_can can_test.cpp)
# vdc_protocol: the identifier scheme, filters and segmentation/reassembly (protocol/can.hpp).
target_link_libraries(test_drivers_can PRIVATE vdc_can vdc_protocol GTest::gtest_main)
# One CTest test runs the whole gtest binary on vcan: natively when the host kernel has vcan,
# else inside UML; 77 (skipped) only when neither exists.
add_test(NAME drivers.can
         COMMAND ${PROJECT_SOURCE_DIR}/tools/uml/run-can-tests.sh $<TARGET_FILE:test_drivers_can>)
set_tests_properties(drivers.can PROPERTIES LABELS can SKIP_RETURN_CODE 77 TIMEOUT 180 RUN_SERIAL TRUE)
