# vdc_canopen: a passive CANopen core (CiA 301 services, CiA 402 drive profile). No I/O, no
# threads, no clock: frames and the time are handed in, frames to send come out. Serves both
# sides: the host (SDO client, NMT master, heartbeat consumer, power sequencer) and a device
# (object dictionary, SDO server, NMT slave, PDOs, power state machine). docs/canopen.md.
add_library(vdc_canopen STATIC
  src/sdo_abort.cpp src/object_dictionary.cpp src/sdo_server.cpp src/sdo_client.cpp src/nmt.cpp
  src/heartbeat_consumer.cpp src/emcy.cpp src/pdo_mapping.cpp src/device_pdo.cpp src/cia402.cpp
  src/cia402_sequencer.cpp src/cia402_device.cpp src/cia402_pdo.cpp src/si_scaling.cpp)
target_include_directories(vdc_canopen PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
set_target_properties(vdc_canopen PROPERTIES POSITION_INDEPENDENT_CODE ON)

# vdc_canopen_port: the edge to a bus: frames over a drv::Transport (SocketCAN), the filters of
# a host and a device, and a blocking SDO client for configuration time.
add_library(vdc_canopen_port STATIC src/can_port.cpp)
target_link_libraries(vdc_canopen_port PUBLIC vdc_canopen vdc_can vdc_rt)
set_target_properties(vdc_canopen_port PROPERTIES POSITION_INDEPENDENT_CODE ON)
