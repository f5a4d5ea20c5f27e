add_executable(test_master trajectory_test.cpp statistics_test.cpp reply_tracker_test.cpp
               master_node_test.cpp recovery_test.cpp standard_trajectory_test.cpp bus_budget_test.cpp
               startup_test.cpp stream_test.cpp)
target_link_libraries(test_master PRIVATE vdc_master vdc_module_node vdc_robot vdc_rt_allocation_counter GTest::gtest_main)
target_include_directories(test_master PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/tests/common)
gtest_discover_tests(test_master PROPERTIES LABELS unit DISCOVERY_TIMEOUT 30)
target_compile_definitions(test_master PRIVATE VDCBUS_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                           VDC_MASTER_BIN="$<TARGET_FILE:vdc-master>")
add_dependencies(test_master vdc-master)
