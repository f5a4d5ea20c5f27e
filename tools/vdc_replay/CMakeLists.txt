# vdc-replay: put a capture's master frames (pcap/pcapng, vdc-dump -w or tcpdump) back on a bus
# to test a module daemon against a recorded master (docs/debugging.md, "Replaying a capture").
# Which frames, when and to whom are pure (vdc_replay_core, unit-tested); decoding is vdc-dump's
# (vdc_dump_core), sending the project's raw Ethernet transport (vdc_eth).
find_package(nlohmann_json 3 REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(PCAP REQUIRED IMPORTED_TARGET libpcap)
add_library(vdc_replay_core STATIC src/pacing.cpp src/selection.cpp src/unicast_map.cpp)
target_include_directories(vdc_replay_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(vdc_replay_core PUBLIC vdc_dump_core vdc_protocol)
add_executable(vdc-replay src/main.cpp)
target_link_libraries(vdc-replay PRIVATE vdc_replay_core vdc_eth vdc_support vdc_rt PkgConfig::PCAP
  nlohmann_json::nlohmann_json CLI11::CLI11)
