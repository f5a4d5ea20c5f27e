# vdc_sim_arm: the virtual arm (MuJoCo model from a RobotDescription, perturbation, the plant's
# non-ideal effects (plant_effects.hpp), the lock-step / real-time server over vdc_joint's shared
# segment); vdc-sim-arm: its program.
# MuJoCo's CMake config pulls in OpenGL for its renderer; the physics needs only the library.
find_path(MUJOCO_INCLUDE_DIR mujoco/mujoco.h REQUIRED)
find_library(MUJOCO_LIBRARY mujoco REQUIRED)

add_library(vdc_sim_arm STATIC
  src/perturbation.cpp src/mjcf_model.cpp src/sim_arm.cpp src/sim_server.cpp src/sim_report.cpp
  src/plant_effects.cpp src/gaussian_stream.cpp src/plant_sensors.cpp)
target_include_directories(vdc_sim_arm PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include ${MUJOCO_INCLUDE_DIR})
# vdc_rt: the truth log's ring and the allocation watch of the stepping loop.
target_link_libraries(vdc_sim_arm PUBLIC vdc_joint vdc_robot vdc_core vdc_support vdc_rt ${MUJOCO_LIBRARY})

add_executable(vdc-sim-arm src/main.cpp)
# vdc_rt_allocation_counter: the summary's rt_allocations counts (docs/results.md "Soak").
target_link_libraries(vdc-sim-arm PRIVATE vdc_sim_arm vdc_rt_allocation_counter CLI11::CLI11)
