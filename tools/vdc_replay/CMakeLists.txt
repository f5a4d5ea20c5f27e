# vdc-replay: put a capture's master frames (pcap/pcapng, vdc-dump -w or tcpdump; or a candump
# log) back on a bus to test a module daemon against a recorded master (docs/debugging.md,
# "Replaying a capture"). Which frames, when and to whom are pure (vdc_replay_core,
# unit-tested); decoding is vdc-dump's (vdc_dump_core: frames, the candump parser), sending the
# project's raw Ethernet transport (vdc_eth) or SocketCAN frame transport (vdc_can).
find_package(nlohmann_json 3 REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(PCAP REQUIRED IMPORTED_TARGET libpcap)
add_library(vdc_replay_core STATIC src/pacing.cpp src/selection.cpp src/unicast_map.cpp src/can_selection.cpp)
target_include_directories(vdc_replay_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(vdc_replay_core PUBLIC vdc_dump_core vdc_protocol)
add_executable(vdc-replay src/main.cpp src/can_replay.cpp)
target_link_libraries(vdc-replay PRIVATE vdc_replay_core vdc_eth vdc_can vdc_support vdc_rt PkgConfig::PCAP
  nlohmann_json::nlohmann_json CLI11::CLI11)
