# vdc-hil: hardware in the loop on one machine (docs/hil.md). Network namespaces + veth + a
# Linux bridge via iproute2 (fork/exec of `ip`), the virtual arm, one vdc-moduled per module
# and vdc-master; merges their JSON, plots the master's per-cycle log with gnuplot.
find_package(nlohmann_json 3 REQUIRED)
add_library(vdc_hil_lib STATIC
  src/naming.cpp src/process.cpp src/topology.cpp src/debris.cpp src/fault_plan.cpp
  src/summary.cpp src/plot.cpp src/harness.cpp src/floor.cpp src/cyclictest.cpp src/csv_table.cpp
  src/recovery.cpp src/drives.cpp src/rogue.cpp src/impair.cpp src/stall.cpp)
# The soak figures (RSS, rt_allocations, lost replies per minute): docs/hil.md "soak".
target_sources(vdc_hil_lib PRIVATE src/soak.cpp)
target_include_directories(vdc_hil_lib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(vdc_hil_lib PUBLIC vdc_robot vdc_joint vdc_eth vdc_support vdc_impair_core PRIVATE vdc_master vdc_rt)
target_compile_definitions(vdc_hil_lib PRIVATE VDCBUS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

add_executable(vdc-hil src/main.cpp)
target_link_libraries(vdc-hil PRIVATE vdc_hil_lib CLI11::CLI11)
