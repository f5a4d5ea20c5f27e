# vdc_eth: raw Ethernet transport (AF_PACKET).
add_library(vdc_eth STATIC src/eth_transport.cpp src/packet_rx_ring.cpp)
target_include_directories(vdc_eth PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(vdc_eth PUBLIC vdc_transport)
set_target_properties(vdc_eth PROPERTIES POSITION_INDEPENDENT_CODE ON)
