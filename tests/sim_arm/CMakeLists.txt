find_package(orocos_kdl REQUIRED)
add_executable(test_sim_arm sim_arm_dynamics_test.cpp perturbation_test.cpp sim_server_test.cpp
  sim_arm_binary_test.cpp plant_effects_test.cpp)
target_link_libraries(test_sim_arm PRIVATE vdc_sim_arm ${orocos_kdl_LIBRARIES} GTest::gtest_main)
target_include_directories(test_sim_arm PRIVATE ${orocos_kdl_INCLUDE_DIRS})
get_filename_component(_vdc_top ${CMAKE_CURRENT_SOURCE_DIR}/../.. ABSOLUTE)
target_compile_definitions(test_sim_arm PRIVATE VDCBUS_SOURCE_DIR="${_vdc_top}"
  VDC_SIM_ARM_BIN="$<TARGET_FILE:vdc-sim-arm>")
add_dependencies(test_sim_arm vdc-sim-arm)
gtest_discover_tests(test_sim_arm TEST_PREFIX "sim_arm." PROPERTIES LABELS unit)
