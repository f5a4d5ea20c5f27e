# vdc-dump CLI tests (unit: synthetic captures, no privileges), the Wireshark dissector
# check with tshark (unit; skipped when tshark is absent) and live capture on veth (veth, root).
if(TARGET vdc-dump)
  find_package(nlohmann_json 3 REQUIRED)
  find_package(PkgConfig REQUIRED)
  pkg_check_modules(PCAP_T REQUIRED IMPORTED_TARGET libpcap)
  set(_labels_dump_cli_test unit)
  set(_labels_tshark_dissector_test unit)
  set(_labels_live_capture_test veth)
  foreach(t dump_cli_test tshark_dissector_test live_capture_test)
    if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${t}.cpp)
      add_executable(${t} ${t}.cpp)
      target_link_libraries(${t} PRIVATE vdc_protocol vdc_robot PkgConfig::PCAP_T nlohmann_json::nlohmann_json GTest::gtest_main)
      target_compile_definitions(${t} PRIVATE VDC_DUMP_BIN="$<TARGET_FILE:vdc-dump>"
        VDCBUS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
      add_dependencies(${t} vdc-dump)
      gtest_discover_tests(${t} PROPERTIES LABELS ${_labels_${t}} DISCOVERY_TIMEOUT 60)
    endif()
  endforeach()
endif()

# HIL capture test: needs vdc-hil (tools/vdc_hil) and the programs it starts.
if(TARGET vdc-dump AND TARGET vdc-hil)
  add_executable(hil_capture_test hil_capture_test.cpp)
  target_link_libraries(hil_capture_test PRIVATE nlohmann_json::nlohmann_json GTest::gtest_main)
  target_compile_definitions(hil_capture_test PRIVATE VDC_DUMP_BIN="$<TARGET_FILE:vdc-dump>"
    VDC_HIL_BIN="$<TARGET_FILE:vdc-hil>")
  add_dependencies(hil_capture_test vdc-dump vdc-hil)
  foreach(dep vdc-master vdc-moduled vdc-sim-arm)
    if(TARGET ${dep})
      add_dependencies(hil_capture_test ${dep})
    endif()
  endforeach()
  gtest_discover_tests(hil_capture_test PROPERTIES LABELS hil RUN_SERIAL TRUE TIMEOUT 300 DISCOVERY_TIMEOUT 60)
endif()

