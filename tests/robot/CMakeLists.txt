find_package(orocos_kdl REQUIRED)
add_executable(robot_file_test robot_file_test.cpp robot_file_errors_test.cpp robot_gravity_test.cpp key_file_test.cpp
               keygen_cli_test.cpp)
target_link_libraries(robot_file_test PRIVATE vdc_robot ${orocos_kdl_LIBRARIES} GTest::gtest_main)
target_include_directories(robot_file_test PRIVATE ${orocos_kdl_INCLUDE_DIRS})
target_compile_definitions(robot_file_test PRIVATE VDCBUS_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                           VDC_KEYGEN_BIN="$<TARGET_FILE:vdc-keygen>")
target_include_directories(robot_file_test PRIVATE ${PROJECT_SOURCE_DIR}/tests/common)
add_dependencies(robot_file_test vdc-keygen)
gtest_discover_tests(robot_file_test TEST_PREFIX "robot." PROPERTIES LABELS unit)
