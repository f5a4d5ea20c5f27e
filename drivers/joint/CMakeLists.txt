# vdc_joint: the joint hardware interface (joint_hardware.hpp) and SimulatedJoint, its
# implementation over vdc-sim-arm's shared memory. No MuJoCo here: daemons link only this.
add_library(vdc_joint STATIC src/shared_segment.cpp src/simulated_joint.cpp src/joint_fault_text.cpp)
target_include_directories(vdc_joint PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(vdc_joint PUBLIC Threads::Threads rt)
target_include_directories(vdc_joint PRIVATE ${PROJECT_SOURCE_DIR}/rt/include)  # support/bit_names.hpp
set_target_properties(vdc_joint PROPERTIES POSITION_INDEPENDENT_CODE ON)

# vdc_joint_factory: a joint chosen by URI (joint_factory.hpp): sim:, plugin: (PluginJoint,
# the C ABI of joint_plugin.h) and every driver that registers its scheme from its own .cpp.
# An OBJECT library: such a driver's object is referred to by no one, and a static library
# would let the linker drop it with its registration; a program that links this target
# directly gets every object. Link it directly (the objects do not pass through a library).
add_library(vdc_joint_factory OBJECT src/joint_factory.cpp src/joint_uri.cpp src/plugin_joint.cpp)
target_link_libraries(vdc_joint_factory PUBLIC vdc_joint vdc_core ${CMAKE_DL_LIBS})
# Self-registering drivers, each built when its source is in the tree.
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/src/cia402_joint.cpp)
  target_sources(vdc_joint_factory PRIVATE src/cia402_joint.cpp)
  # vdc_canopen_port: the CANopen core (vdc_canopen), its SocketCAN edge and vdc_can.
  target_link_libraries(vdc_joint_factory PUBLIC vdc_canopen_port)
endif()

add_subdirectory(plugins/example_spring)
