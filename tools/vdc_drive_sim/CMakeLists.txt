# vdc-drive-sim: a CiA 402 drive (CANopen, cyclic synchronous torque) on SocketCAN
# (docs/canopen.md). vdc_drive_sim_core is the I/O-free device (dictionary, DriveDevice, the
# joint models), also linked by the tests; main.cpp is the edge (socket, clock, signals, JSON).
add_library(vdc_drive_sim_core STATIC src/drive_dictionary.cpp src/drive_device.cpp src/own_joint.cpp
  src/segment_joint.cpp)
target_include_directories(vdc_drive_sim_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(vdc_drive_sim_core PUBLIC vdc_canopen vdc_joint)

add_executable(vdc-drive-sim src/main.cpp)
target_link_libraries(vdc-drive-sim PRIVATE vdc_drive_sim_core vdc_canopen_port vdc_support CLI11::CLI11)
