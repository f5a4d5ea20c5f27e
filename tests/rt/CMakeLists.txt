add_executable(test_rt rt_test.cpp)
target_link_libraries(test_rt PRIVATE vdc_rt vdc_rt_allocation_counter GTest::gtest_main)
gtest_discover_tests(test_rt PROPERTIES LABELS unit)
