# vdc_support: what every program shares outside the real-time path, one concept per header
# under include/vdcbus/support/: the JSON writer (json_output), the nearest-rank percentile,
# the finite-number field and CSV reader (number_field), the program's spdlog logger
# (program_log) and the command-line habits (command_line: --version, exit 2 on usage errors).
add_library(vdc_support STATIC src/json_output.cpp src/percentile.cpp src/number_field.cpp src/program_log.cpp
                               src/command_line.cpp)
target_include_directories(vdc_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(vdc_support PUBLIC nlohmann_json::nlohmann_json spdlog::spdlog CLI11::CLI11)
target_compile_definitions(vdc_support PRIVATE VDCBUS_VERSION="${PROJECT_VERSION}")
set_target_properties(vdc_support PROPERTIES POSITION_INDEPENDENT_CODE ON)

# vdc_rt: real-time support shared by vdc-master, vdc-moduled and the transports: the one clock
# (clock.hpp, CLOCK_MONOTONIC ns), the SPSC log ring, RT set-up. Links vdc_support, so every
# program that links vdc_rt has both.
add_library(vdc_rt STATIC src/realtime.cpp src/clock.cpp)
target_include_directories(vdc_rt PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(vdc_rt PUBLIC vdc_support Threads::Threads)
set_target_properties(vdc_rt PROPERTIES POSITION_INDEPENDENT_CODE ON)
# Counts heap allocations per thread (AllocationGuard): the tests and the three real-time
# programs link it (one thread-local increment per operator new; docs/results.md, "Soak").
add_library(vdc_rt_allocation_counter OBJECT src/allocation_counter.cpp)
target_include_directories(vdc_rt_allocation_counter PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
