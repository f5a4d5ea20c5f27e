# vdc-moduled: one process per module running the module side of VDC (seed Steps 4 and 8).
# vdc_module_node is the I/O-free core (ModuleNode, state machine, descriptor identity);
# src/main.cpp is the I/O edge (EthTransport, RT thread, SimulatedJoint, logging).
find_package(PkgConfig REQUIRED)
pkg_check_modules(SODIUM REQUIRED IMPORTED_TARGET libsodium)

add_library(vdc_module_node STATIC src/module_node.cpp src/descriptor_identity.cpp)
target_include_directories(vdc_module_node PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
# vdc_joint for the JointHardware interface header; vdc_rt for SpscRing.
target_link_libraries(vdc_module_node PUBLIC vdc_core vdc_protocol vdc_joint vdc_rt PRIVATE vdc_robot PkgConfig::SODIUM)

add_executable(vdc-moduled src/main.cpp)
target_link_libraries(vdc-moduled PRIVATE vdc_module_node vdc_robot vdc_eth vdc_joint vdc_rt
                      CLI11::CLI11 spdlog::spdlog)
