# bench_sim_publish: the virtual arm's publish path (SimServer::publish) for 12 modules with
# nobody waiting, against the same with waiters registered and against 12 FUTEX_WAKE calls
# (the old per-slot scheme) measured in the same run (run by bench/run.sh).
find_package(benchmark REQUIRED)
add_executable(bench_sim_publish sim_publish.cpp)
get_filename_component(_vdc_top ${CMAKE_CURRENT_SOURCE_DIR}/../.. ABSOLUTE)
target_compile_definitions(bench_sim_publish PRIVATE VDCBUS_SOURCE_DIR="${_vdc_top}")
target_link_libraries(bench_sim_publish PRIVATE vdc_sim_arm benchmark::benchmark)
