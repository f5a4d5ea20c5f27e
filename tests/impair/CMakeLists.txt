# vdc-impair (tools/vdc_impair) and vdc-hil --impair (docs/hil.md, "Impairing the bus").
# unit: the SPEC grammar, the per-direction queue with frames of the test's own, vdc-hil's
# TARGET:SPEC plan. veth: the forwarder on real veth pairs with raw sockets (rates within 4
# binomial sigma, delay from kernel time stamps, the same seed the same pattern). hil: five
# 5-second vdc-hil runs, one impairment each. veth and hil need root and fail without it.
find_package(nlohmann_json 3 REQUIRED)
add_executable(test_impair_spec impair_spec_test.cpp)
target_link_libraries(test_impair_spec PRIVATE vdc_impair_core vdc_hil_lib GTest::gtest_main)
gtest_discover_tests(test_impair_spec TEST_PREFIX "unit." PROPERTIES LABELS unit)

add_executable(test_impair_veth impair_veth_test.cpp)
target_link_libraries(test_impair_veth PRIVATE vdc_hil_lib vdc_support nlohmann_json::nlohmann_json GTest::gtest_main)
target_compile_definitions(test_impair_veth PRIVATE VDC_IMPAIR_BIN="$<TARGET_FILE:vdc-impair>")
add_dependencies(test_impair_veth vdc-impair)
gtest_discover_tests(test_impair_veth TEST_PREFIX "veth." PROPERTIES LABELS veth RUN_SERIAL TRUE TIMEOUT 120)

add_executable(test_impair_hil impair_hil_test.cpp)
target_link_libraries(test_impair_hil PRIVATE vdc_hil_lib nlohmann_json::nlohmann_json GTest::gtest_main)
target_include_directories(test_impair_hil PRIVATE ${PROJECT_SOURCE_DIR}/tests/hil)
target_compile_definitions(test_impair_hil PRIVATE VDC_HIL_BIN="$<TARGET_FILE:vdc-hil>")
add_dependencies(test_impair_hil vdc-hil vdc-sim-arm vdc-moduled vdc-master vdc-impair)
gtest_discover_tests(test_impair_hil TEST_PREFIX "hil." PROPERTIES LABELS hil RUN_SERIAL TRUE TIMEOUT 120)
