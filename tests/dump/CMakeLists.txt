# vdc-dump CLI tests (unit: synthetic captures, no privileges) and the Wireshark dissector
# check with tshark (unit; skipped when tshark is absent).
if(TARGET vdc-dump)
  find_package(nlohmann_json 3 REQUIRED)
  find_package(PkgConfig REQUIRED)
  pkg_check_modules(PCAP_T REQUIRED IMPORTED_TARGET libpcap)
  foreach(t dump_cli_test tshark_dissector_test)
    if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${t}.cpp)
      add_executable(${t} ${t}.cpp)
      target_link_libraries(${t} PRIVATE vdc_protocol vdc_robot PkgConfig::PCAP_T nlohmann_json::nlohmann_json GTest::gtest_main)
      target_compile_definitions(${t} PRIVATE VDC_DUMP_BIN="$<TARGET_FILE:vdc-dump>"
        VDCBUS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
      add_dependencies(${t} vdc-dump)
      gtest_discover_tests(${t} PROPERTIES LABELS unit DISCOVERY_TIMEOUT 60)
    endif()
  endforeach()
endif()
