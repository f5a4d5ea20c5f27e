# vdc-dump CLI tests (unit: synthetic Ethernet and CAN captures, tagged ones with --auth-key, no
# privileges), the Wireshark dissector check with tshark (unit; fails when tshark is absent),
# live capture on veth (veth, root) and on vcan (can).
if(TARGET vdc-dump)
  find_package(nlohmann_json 3 REQUIRED)
  find_package(PkgConfig REQUIRED)
  pkg_check_modules(PCAP_T REQUIRED IMPORTED_TARGET libpcap)
  set(_labels_dump_cli_test unit)
  set(_labels_tshark_dissector_test unit)
  set(_labels_live_capture_test veth)
  set(_labels_can_dump_test unit)
  set(_labels_dump_auth_test unit)
  set(_labels_dump_display_test unit)
  foreach(t dump_cli_test tshark_dissector_test live_capture_test can_dump_test dump_auth_test dump_display_test)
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

# The tag checker itself (tools/vdc_dump/src/tag_check.hpp), fed frames in the test's process.
if(TARGET vdc_dump_core AND TARGET vdc-dump)
  add_executable(tag_check_test tag_check_test.cpp)
  target_link_libraries(tag_check_test PRIVATE vdc_dump_core vdc_protocol PkgConfig::PCAP_T GTest::gtest_main)
  gtest_discover_tests(tag_check_test PROPERTIES LABELS unit DISCOVERY_TIMEOUT 60)
endif()

# vdc-dump live on vcan (label can): through tools/uml/run-can-tests.sh, natively when the kernel
# has vcan, else inside User-Mode Linux; 77 (skipped) only when neither exists. One CTest test
# runs the whole gtest binary (the FD and the classic interface).
if(TARGET vdc-dump AND TARGET vdc_can)
  add_executable(test_dump_can can_live_test.cpp)
  target_link_libraries(test_dump_can PRIVATE vdc_can vdc_protocol nlohmann_json::nlohmann_json GTest::gtest_main)
  target_compile_definitions(test_dump_can PRIVATE VDC_DUMP_BIN="$<TARGET_FILE:vdc-dump>")
  add_dependencies(test_dump_can vdc-dump)
  add_test(NAME dump.can COMMAND ${PROJECT_SOURCE_DIR}/tools/uml/run-can-tests.sh $<TARGET_FILE:test_dump_can>)
  set_tests_properties(dump.can PROPERTIES LABELS can SKIP_RETURN_CODE 77 TIMEOUT 180 RUN_SERIAL TRUE)
endif()

# HIL capture test: needs vdc-hil (tools/vdc_hil) and the programs it starts.
if(TARGET vdc-dump AND TARGET vdc-hil)
  add_executable(hil_capture_test hil_capture_test.cpp)
  target_link_libraries(hil_capture_test PRIVATE vdc_hil_lib nlohmann_json::nlohmann_json GTest::gtest_main)
  target_include_directories(hil_capture_test PRIVATE ${PROJECT_SOURCE_DIR}/tests/common)
  target_compile_definitions(hil_capture_test PRIVATE VDC_DUMP_BIN="$<TARGET_FILE:vdc-dump>"
    VDC_HIL_BIN="$<TARGET_FILE:vdc-hil>" VDC_HIL="$<TARGET_FILE:vdc-hil>" VDCBUS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  add_dependencies(hil_capture_test vdc-dump vdc-hil)
  foreach(dep vdc-master vdc-moduled vdc-sim-arm)
    if(TARGET ${dep})
      add_dependencies(hil_capture_test ${dep})
    endif()
  endforeach()
  # On Ethernet natively; the CAN capture (vdc-hil --bus can) through tools/uml/run-can-tests.sh.
  gtest_discover_tests(hil_capture_test TEST_FILTER "DumpHil.*" PROPERTIES LABELS hil RUN_SERIAL TRUE TIMEOUT 300
                       DISCOVERY_TIMEOUT 60)
  add_test(NAME dump.hil_can COMMAND ${PROJECT_SOURCE_DIR}/tools/uml/run-can-tests.sh $<TARGET_FILE:hil_capture_test>
           --gtest_filter=DumpHilCan.*)
  set_tests_properties(dump.hil_can PROPERTIES LABELS hil SKIP_RETURN_CODE 77 TIMEOUT 300 RUN_SERIAL TRUE
                       ENVIRONMENT "VDC_UML_TIMEOUT=240")
endif()

