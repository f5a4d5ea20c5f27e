# vdc-impair: a userspace impairment forwarder between two interfaces (drop, delay, jitter, dup,
# reorder, corrupt), used by vdc-hil --impair (docs/hil.md, "Impairing the bus"). The SPEC parser
# and the per-direction queue are pure (vdc_impair_core, unit-tested); the sockets are the edge.
find_package(nlohmann_json 3 REQUIRED)
add_library(vdc_impair_core STATIC src/spec.cpp src/lane.cpp)
target_include_directories(vdc_impair_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/src)
add_executable(vdc-impair src/main.cpp src/forwarder.cpp)
target_link_libraries(vdc-impair PRIVATE vdc_impair_core vdc_support vdc_rt nlohmann_json::nlohmann_json CLI11::CLI11)
