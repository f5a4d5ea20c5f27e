# vdc-dump: libpcap capture decoder and cycle statistics (docs/debugging.md). Decoding and CAN
# reassembly are the protocol library's; this folder only frames, prints and counts.
find_package(nlohmann_json 3 REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(PCAP REQUIRED IMPORTED_TARGET libpcap)
add_library(vdc_dump_core STATIC src/frame.cpp src/type_names.cpp src/time_format.cpp src/display_filter.cpp src/can_link.cpp src/candump.cpp src/summary.cpp src/output.cpp src/tag_check.cpp src/ethertype_option.cpp)
target_include_directories(vdc_dump_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(vdc_dump_core PUBLIC vdc_protocol vdc_support)
add_executable(vdc-dump src/main.cpp)
target_link_libraries(vdc-dump PRIVATE vdc_dump_core vdc_robot PkgConfig::PCAP CLI11::CLI11)
