# bench_control_cycle: one VDC cycle's computation (master Steps 2, 6 + every module's Steps
# 4, 8) against KDL's ChainIdSolver_RNE on the same chain and states (run by bench/run.sh).
find_package(benchmark REQUIRED)
find_package(orocos_kdl REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
add_executable(bench_control_cycle control_cycle.cpp)
# The random-robot generator and the KDL chain of the exactness tests.
target_include_directories(bench_control_cycle PRIVATE ${PROJECT_SOURCE_DIR}/tests/core ${orocos_kdl_INCLUDE_DIRS})
target_link_libraries(bench_control_cycle PRIVATE vdc_core vdc_protocol vdc_rt_allocation_counter benchmark::benchmark ${orocos_kdl_LIBRARIES}
                      vdc_support)
