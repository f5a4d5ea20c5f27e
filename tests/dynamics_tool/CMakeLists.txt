find_package(orocos_kdl REQUIRED)
add_executable(test_vdc_dynamics vdc_dynamics_test.cpp)
target_link_libraries(test_vdc_dynamics PRIVATE vdc_robot ${orocos_kdl_LIBRARIES} GTest::gtest_main)
target_include_directories(test_vdc_dynamics PRIVATE ${orocos_kdl_INCLUDE_DIRS} ${PROJECT_SOURCE_DIR}/tests/core)
target_compile_definitions(test_vdc_dynamics PRIVATE VDC_DYNAMICS_BIN="$<TARGET_FILE:vdc-dynamics>"
                           VDCBUS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(test_vdc_dynamics vdc-dynamics)
gtest_discover_tests(test_vdc_dynamics PROPERTIES LABELS unit)
