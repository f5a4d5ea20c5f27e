find_package(orocos_kdl REQUIRED)
add_executable(test_core regressor_test.cpp exactness_test.cpp p_function_test.cpp
               power_flow_test.cpp signal_recreation_test.cpp spatial_test.cpp)
target_link_libraries(test_core PRIVATE vdc_core ${orocos_kdl_LIBRARIES} GTest::gtest_main)
target_include_directories(test_core PRIVATE ${orocos_kdl_INCLUDE_DIRS})
gtest_discover_tests(test_core PROPERTIES LABELS unit)
