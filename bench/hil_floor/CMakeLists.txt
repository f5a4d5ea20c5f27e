# bench_hil_floor: the floor of the HIL bus, the OS and the bridge alone for one cycle's message
# pattern (tools/vdc_hil/src/floor.hpp, docs/benchmarks.md). Run by bench/run.sh; needs root.
find_package(nlohmann_json 3 REQUIRED)
add_executable(bench_hil_floor main.cpp)
target_link_libraries(bench_hil_floor PRIVATE vdc_hil_lib CLI11::CLI11 nlohmann_json::nlohmann_json)
