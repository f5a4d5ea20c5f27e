# vdc_joint: the joint hardware interface (joint_hardware.hpp) and SimulatedJoint, its
# implementation over vdc-sim-arm's shared memory. No MuJoCo here: daemons link only this.
add_library(vdc_joint STATIC src/shared_segment.cpp src/simulated_joint.cpp)
target_include_directories(vdc_joint PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(vdc_joint PUBLIC Threads::Threads rt)
set_target_properties(vdc_joint PROPERTIES POSITION_INDEPENDENT_CODE ON)
