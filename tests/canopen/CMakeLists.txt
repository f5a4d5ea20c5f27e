# CANopen tests. unit: the passive core (drivers/canopen) in process: SDO client against
# server, NMT, heartbeat, EMCY, PDO configuration, the CiA 402 power state machine, SI scaling.
add_executable(test_canopen_unit sdo_test.cpp services_test.cpp pdo_test.cpp cia402_test.cpp si_scaling_test.cpp)
target_link_libraries(test_canopen_unit PRIVATE vdc_canopen GTest::gtest_main)
gtest_discover_tests(test_canopen_unit TEST_PREFIX "canopen." PROPERTIES LABELS unit)
