# CANopen tests. unit: the passive core (drivers/canopen) in process: SDO client against
# server, NMT, heartbeat, EMCY, PDO configuration, the CiA 402 power state machine, SI scaling.
add_executable(test_canopen_unit sdo_test.cpp services_test.cpp pdo_test.cpp cia402_test.cpp si_scaling_test.cpp)
target_link_libraries(test_canopen_unit PRIVATE vdc_canopen GTest::gtest_main)
gtest_discover_tests(test_canopen_unit TEST_PREFIX "canopen." PROPERTIES LABELS unit)

# The simulated drive (tools/vdc_drive_sim's I/O-free DriveDevice) in process.
add_executable(test_canopen_drive drive_device_test.cpp)
target_link_libraries(test_canopen_drive PRIVATE vdc_drive_sim_core vdc_rt GTest::gtest_main)
gtest_discover_tests(test_canopen_drive TEST_PREFIX "canopen." PROPERTIES LABELS unit)

# Cia402Joint (drivers/joint) against the simulated drive in process, on the real clock.
add_executable(test_canopen_joint cia402_joint_test.cpp)
target_link_libraries(test_canopen_joint PRIVATE vdc_joint_factory vdc_drive_sim_core vdc_rt vdc_rt_allocation_counter
  GTest::gtest_main)
gtest_discover_tests(test_canopen_joint TEST_PREFIX "canopen." PROPERTIES LABELS unit)

# can: SDO, Cia402Joint and can-utils against vdc-drive-sim on vcan, natively when the host
# kernel has vcan, else inside UML (tools/uml/run-can-tests.sh); 77 (skipped) only when neither
# exists, a failing guest fails the test. The simulator's path is compiled in (the guest starts
# with an empty environment).
add_executable(test_canopen_can can_test.cpp)
target_link_libraries(test_canopen_can PRIVATE vdc_joint_factory vdc_canopen_port vdc_rt GTest::gtest_main)
target_compile_definitions(test_canopen_can PRIVATE VDC_DRIVE_SIM="$<TARGET_FILE:vdc-drive-sim>")
add_dependencies(test_canopen_can vdc-drive-sim)
add_test(NAME canopen.can
         COMMAND ${PROJECT_SOURCE_DIR}/tools/uml/run-can-tests.sh $<TARGET_FILE:test_canopen_can>)
set_tests_properties(canopen.can PROPERTIES LABELS can SKIP_RETURN_CODE 77 TIMEOUT 300 RUN_SERIAL TRUE)

# can: the whole arm behind simulated CiA 402 drives (vdc-hil --drives cia402), both tests in one
# UML boot; vdc-hil finds its programs beside itself. CsvTable (vdc_hil_lib) reads the logs.
add_executable(test_canopen_arm arm_can_test.cpp)
target_link_libraries(test_canopen_arm PRIVATE vdc_hil_lib nlohmann_json::nlohmann_json GTest::gtest_main)
target_include_directories(test_canopen_arm PRIVATE ${PROJECT_SOURCE_DIR}/tests/common)
target_compile_definitions(test_canopen_arm PRIVATE VDC_HIL="$<TARGET_FILE:vdc-hil>"
                           VDCBUS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(test_canopen_arm vdc-hil vdc-sim-arm vdc-moduled vdc-master vdc-drive-sim)
add_test(NAME canopen.arm_can
         COMMAND ${PROJECT_SOURCE_DIR}/tools/uml/run-can-tests.sh $<TARGET_FILE:test_canopen_arm>)
set_tests_properties(canopen.arm_can PROPERTIES LABELS can SKIP_RETURN_CODE 77 TIMEOUT 400 RUN_SERIAL TRUE
                     ENVIRONMENT "VDC_UML_TIMEOUT=360")
