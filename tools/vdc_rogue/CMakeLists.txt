# vdc-rogue: a station without the bus key on the HIL bridge, attacking the arm (docs/hil.md,
# "A rogue station"). Frame building and what it learns off the wire are pure (vdc_rogue_core,
# unit-tested); the AF_PACKET socket and the pcap files are the edge.
find_package(nlohmann_json 3 REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(PCAP REQUIRED IMPORTED_TARGET libpcap)
add_library(vdc_rogue_core STATIC src/frames.cpp src/bus_view.cpp src/attacks.cpp)
target_include_directories(vdc_rogue_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(vdc_rogue_core PUBLIC vdc_protocol nlohmann_json::nlohmann_json)
add_executable(vdc-rogue src/main.cpp src/rogue.cpp src/packet_socket.cpp src/capture_file.cpp)
target_link_libraries(vdc-rogue PRIVATE vdc_rogue_core vdc_support vdc_rt PkgConfig::PCAP CLI11::CLI11)
