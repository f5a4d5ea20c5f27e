add_executable(test_support support_test.cpp)
target_link_libraries(test_support PRIVATE vdc_support vdc_protocol GTest::gtest_main)
gtest_discover_tests(test_support PROPERTIES LABELS unit)
