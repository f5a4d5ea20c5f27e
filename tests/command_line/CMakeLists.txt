# Every program keeps the same command-line habits (README.md, "Command-line habits"):
# each built one is run with --version, --help and an unknown option.
set(_programs vdc-master vdc-moduled vdc-sim-arm vdc-hil vdc-dump vdc-dynamics vdc-budget vdc-rogue
              vdc-impair vdc-keygen vdc-drive-sim vdc-replay vdc-scan vdc-ctl bench_transport_rtt bench_hil_floor)
set(_list "")
foreach(p ${_programs})
  list(APPEND _list "${p}=$<TARGET_FILE:${p}>")
endforeach()
list(JOIN _list "," _joined)
add_executable(test_command_line command_line_test.cpp)
target_link_libraries(test_command_line PRIVATE GTest::gtest_main)
target_include_directories(test_command_line PRIVATE ${CMAKE_SOURCE_DIR}/tests/common)
target_compile_definitions(test_command_line PRIVATE VDC_PROGRAMS="${_joined}" VDCBUS_VERSION="${PROJECT_VERSION}")
add_dependencies(test_command_line ${_programs})
gtest_discover_tests(test_command_line PROPERTIES LABELS unit)
