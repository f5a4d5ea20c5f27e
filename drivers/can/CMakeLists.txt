# vdc_can: SocketCAN transport (CAN_RAW, FD and classic). Builds everywhere: linux/can.h is
# part of the kernel headers; a kernel without CONFIG_CAN fails at run time with a clear error.
# vdc_can also carries whole vdc messages over it (CanMessageTransport: the protocol's CAN
# identifiers, segmentation and reassembly).
add_library(vdc_can STATIC src/can_transport.cpp src/can_message_transport.cpp src/can_bitrate.cpp)
target_include_directories(vdc_can PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(vdc_can PUBLIC vdc_transport vdc_protocol)
set_target_properties(vdc_can PROPERTIES POSITION_INDEPENDENT_CODE ON)
