# vdc-replay: its pure parts (unit), its command line (unit: usage and input errors, no
# privileges), a recorded master replayed onto a fresh module daemon on veth pairs (veth,
# root; fails without root), and a candump log replayed onto one on CAN FD and classic CAN
# (can: vcan natively or inside User-Mode Linux).
if(TARGET vdc-replay)
  find_package(nlohmann_json 3 REQUIRED)
  find_package(PkgConfig REQUIRED)
  pkg_check_modules(PCAP_RP REQUIRED IMPORTED_TARGET libpcap)
  add_executable(replay_core_test replay_core_test.cpp)
  target_link_libraries(replay_core_test PRIVATE vdc_replay_core GTest::gtest_main)
  gtest_discover_tests(replay_core_test PROPERTIES LABELS unit DISCOVERY_TIMEOUT 60)

  add_executable(replay_cli_test replay_cli_test.cpp)
  target_include_directories(replay_cli_test PRIVATE ${PROJECT_SOURCE_DIR}/tests/dump)
  target_link_libraries(replay_cli_test PRIVATE vdc_protocol PkgConfig::PCAP_RP nlohmann_json::nlohmann_json
                        GTest::gtest_main)
  target_compile_definitions(replay_cli_test PRIVATE VDC_REPLAY_BIN="$<TARGET_FILE:vdc-replay>")
  add_dependencies(replay_cli_test vdc-replay)
  gtest_discover_tests(replay_cli_test PROPERTIES LABELS unit DISCOVERY_TIMEOUT 60)

  if(TARGET vdc-master AND TARGET vdc-moduled AND TARGET vdc-dump AND TARGET vdc_joint_example)
    add_executable(replay_veth_test replay_veth_test.cpp)
    target_include_directories(replay_veth_test PRIVATE ${PROJECT_SOURCE_DIR}/tests/common ${PROJECT_SOURCE_DIR}/tests/dump)
    target_link_libraries(replay_veth_test PRIVATE vdc_eth vdc_protocol vdc_rt nlohmann_json::nlohmann_json
                          GTest::gtest_main)
    target_compile_definitions(replay_veth_test PRIVATE VDC_REPLAY_BIN="$<TARGET_FILE:vdc-replay>"
      VDC_DUMP_BIN="$<TARGET_FILE:vdc-dump>" VDC_MASTER_BIN="$<TARGET_FILE:vdc-master>"
      VDC_MODULED_BIN="$<TARGET_FILE:vdc-moduled>" VDCBUS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
    add_dependencies(replay_veth_test vdc-replay vdc-dump vdc-master vdc-moduled vdc_joint_example)
    gtest_discover_tests(replay_veth_test PROPERTIES LABELS veth RUN_SERIAL TRUE TIMEOUT 60 DISCOVERY_TIMEOUT 60)
  endif()

  if(TARGET vdc-moduled AND TARGET vdc_joint_example)
    # One CTest test runs the binary on vcan: natively when the host kernel has vcan, else
    # inside UML (tools/uml/run-can-tests.sh); 77 (skipped) only when neither exists.
    add_executable(test_replay_can replay_can_test.cpp)
    target_include_directories(test_replay_can PRIVATE ${PROJECT_SOURCE_DIR}/tests/common)
    target_link_libraries(test_replay_can PRIVATE vdc_can vdc_eth vdc_protocol vdc_rt nlohmann_json::nlohmann_json
                          GTest::gtest_main)
    target_compile_definitions(test_replay_can PRIVATE VDC_REPLAY_BIN="$<TARGET_FILE:vdc-replay>"
      VDC_MODULED_BIN="$<TARGET_FILE:vdc-moduled>" VDCBUS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
    add_dependencies(test_replay_can vdc-replay vdc-moduled vdc_joint_example)
    add_test(NAME replay.can COMMAND ${PROJECT_SOURCE_DIR}/tools/uml/run-can-tests.sh $<TARGET_FILE:test_replay_can>)
    set_tests_properties(replay.can PROPERTIES LABELS can SKIP_RETURN_CODE 77 TIMEOUT 180 RUN_SERIAL TRUE)
  endif()
endif()
