# vdc-moduled: the module side of VDC (seed Steps 4 and 8) for one module, or several hosted in
# one process. vdc_module_node is the I/O-free core (ModuleNode, state machine, descriptor
# identity, the module list, the node recipe shared by start-up and spares); vdc_module_host
# serves nodes from one real-time thread over their transports; src/main.cpp is the edge
# (options, EthTransport per node, the joint its --joint URI names, logging).
find_package(PkgConfig REQUIRED)
pkg_check_modules(SODIUM REQUIRED IMPORTED_TARGET libsodium)
find_package(nlohmann_json 3 REQUIRED)

add_library(vdc_module_node STATIC src/module_node.cpp src/descriptor_identity.cpp src/module_list.cpp
            src/node_recipe.cpp)
target_include_directories(vdc_module_node PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
# vdc_joint for the JointHardware interface header; vdc_rt for SpscRing.
target_link_libraries(vdc_module_node PUBLIC vdc_core vdc_protocol vdc_joint vdc_rt PRIVATE vdc_robot PkgConfig::SODIUM)

add_library(vdc_module_host STATIC src/module_host.cpp)
target_link_libraries(vdc_module_host PUBLIC vdc_module_node vdc_transport vdc_rt)

add_executable(vdc-moduled src/main.cpp)
# vdc_joint_factory directly: its objects (self-registering joint drivers) only reach a program
# that links it itself.
# vdc_rt_allocation_counter: the host's rt_allocations in --json counts (docs/results.md "Soak").
target_link_libraries(vdc-moduled PRIVATE vdc_module_host vdc_robot vdc_eth vdc_can vdc_joint_factory vdc_rt
                      vdc_rt_allocation_counter CLI11::CLI11 spdlog::spdlog nlohmann_json::nlohmann_json)
# Joint plugins named without a '/' are found in the build's lib/ (the example plugin is built
# there, and with the daemon).
set_target_properties(vdc-moduled PROPERTIES BUILD_RPATH "\$ORIGIN/../lib")
add_dependencies(vdc-moduled vdc_joint_example)
