# hil: end-to-end runs of vdc-hil with the real binaries (vdc-sim-arm, vdc-moduled, vdc-master)
# over network namespaces and a bridge. Need root; each test skips with a message otherwise.
# The swap test computes the arm's gravity torque with KDL (tests/core/kdl_reference.hpp).
find_package(orocos_kdl REQUIRED)
add_executable(test_hil hil_test.cpp)
target_link_libraries(test_hil PRIVATE vdc_hil_lib ${orocos_kdl_LIBRARIES} GTest::gtest_main)
target_include_directories(test_hil PRIVATE ${orocos_kdl_INCLUDE_DIRS})
target_compile_definitions(test_hil PRIVATE VDC_HIL_BIN="$<TARGET_FILE:vdc-hil>"
                           VDCBUS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
foreach(t vdc-hil vdc-sim-arm vdc-moduled vdc-master)
  if(TARGET ${t})
    add_dependencies(test_hil ${t})
  endif()
endforeach()
# 180 s: the swap test makes two runs of up to 80 s each.
gtest_discover_tests(test_hil TEST_PREFIX "hil." PROPERTIES LABELS hil RUN_SERIAL TRUE TIMEOUT 180)

# The floor measurement (tools/vdc_hil/src/floor.hpp) on a 3-module bus. Needs root and fails
# without it instead of skipping: CI runs as root.
add_executable(test_hil_floor floor_test.cpp)
target_link_libraries(test_hil_floor PRIVATE vdc_hil_lib GTest::gtest_main)
gtest_discover_tests(test_hil_floor TEST_PREFIX "hil." PROPERTIES LABELS hil RUN_SERIAL TRUE TIMEOUT 60)

# The cyclictest reference (tools/vdc_hil/src/cyclictest.hpp): the histogram parser (label
# unit, compared with support::percentile) and a 2 s run at FIFO 80 on CPU 1 (label hil;
# needs root and fails without it instead of skipping: CI runs as root).
add_executable(test_cyclictest cyclictest_test.cpp)
target_link_libraries(test_cyclictest PRIVATE vdc_hil_lib GTest::gtest_main)
gtest_discover_tests(test_cyclictest TEST_PREFIX "unit." TEST_FILTER "CyclictestHistogram.*" PROPERTIES LABELS unit)
gtest_discover_tests(test_cyclictest TEST_PREFIX "hil." TEST_FILTER "CyclictestRun.*"
                     PROPERTIES LABELS hil RUN_SERIAL TRUE TIMEOUT 60)

# --plot's gnuplot script from the master's CSV header (label unit: no root, no gnuplot run).
add_executable(test_hil_plot plot_test.cpp)
target_link_libraries(test_hil_plot PRIVATE vdc_hil_lib GTest::gtest_main)
gtest_discover_tests(test_hil_plot TEST_PREFIX "unit." PROPERTIES LABELS unit)

# vdc-hil's fault-injection parsing and recovery records (tools/vdc_hil/src/fault_plan.hpp,
# recovery.hpp) from recorded logs and events with known numbers (label unit: no root).
add_executable(test_hil_recovery fault_plan_test.cpp recovery_test.cpp)
target_link_libraries(test_hil_recovery PRIVATE vdc_hil_lib GTest::gtest_main)
gtest_discover_tests(test_hil_recovery TEST_PREFIX "unit." PROPERTIES LABELS unit)

# The arm over CAN FD (vdc-hil --bus can) against the same run on Ethernet, both in one guest:
# natively where the kernel has vcan, else in User-Mode Linux (tools/uml/run-can-tests.sh),
# where a failed guest fails the test; 77 (skipped) only when neither exists.
add_executable(test_hil_can arm_over_can_test.cpp)
target_link_libraries(test_hil_can PRIVATE vdc_hil_lib nlohmann_json::nlohmann_json GTest::gtest_main)
target_include_directories(test_hil_can PRIVATE ${PROJECT_SOURCE_DIR}/tests/common)
target_compile_definitions(test_hil_can PRIVATE VDC_HIL="$<TARGET_FILE:vdc-hil>" VDCBUS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(test_hil_can vdc-hil vdc-sim-arm vdc-moduled vdc-master)
add_test(NAME hil.arm_over_can COMMAND ${PROJECT_SOURCE_DIR}/tools/uml/run-can-tests.sh $<TARGET_FILE:test_hil_can>)
set_tests_properties(hil.arm_over_can PROPERTIES LABELS hil SKIP_RETURN_CODE 77 TIMEOUT 400 RUN_SERIAL TRUE
                     ENVIRONMENT "VDC_UML_TIMEOUT=360")

# vdc-rogue's frame building and bus view (tools/vdc_rogue/src), label unit: no root.
add_executable(test_rogue_frames rogue_frames_test.cpp)
target_link_libraries(test_rogue_frames PRIVATE vdc_rogue_core GTest::gtest_main)
gtest_discover_tests(test_rogue_frames TEST_PREFIX "unit." PROPERTIES LABELS unit)

# A rogue station on the HIL bridge (vdc-hil --rogue, docs/hil.md): with the bus key it moves
# nothing, without it its spoofed D moves the arm. Needs root and fails without it instead of
# skipping: CI runs as root. Four short runs.
add_executable(test_hil_rogue rogue_test.cpp)
target_link_libraries(test_hil_rogue PRIVATE vdc_hil_lib GTest::gtest_main)
target_compile_definitions(test_hil_rogue PRIVATE VDC_HIL_BIN="$<TARGET_FILE:vdc-hil>")
add_dependencies(test_hil_rogue vdc-hil vdc-sim-arm vdc-moduled vdc-master vdc-rogue)
gtest_discover_tests(test_hil_rogue TEST_PREFIX "hil." PROPERTIES LABELS hil RUN_SERIAL TRUE TIMEOUT 200)

# Floods (vdc-rogue flood_garbage, flood_foreign at 100k frames/s each): modules refuse them all,
# the master keeps its deadlines or says why it stopped. Needs root and fails without it. Two 5 s runs.
add_executable(test_hil_flood flood_test.cpp)
target_link_libraries(test_hil_flood PRIVATE vdc_hil_lib GTest::gtest_main)
target_compile_definitions(test_hil_flood PRIVATE VDC_HIL_BIN="$<TARGET_FILE:vdc-hil>")
add_dependencies(test_hil_flood vdc-hil vdc-sim-arm vdc-moduled vdc-master vdc-rogue)
gtest_discover_tests(test_hil_flood TEST_PREFIX "hil." PROPERTIES LABELS hil RUN_SERIAL TRUE TIMEOUT 120)

# Stalls (vdc-hil --stall-module / --stall-master): a daemon or the master SIGSTOPped for 5, 50
# and 100 periods. Needs root and fails without it instead of skipping: CI runs as root. Five
# short runs.
add_executable(test_hil_stall stall_test.cpp)
target_link_libraries(test_hil_stall PRIVATE vdc_hil_lib GTest::gtest_main)
target_compile_definitions(test_hil_stall PRIVATE VDC_HIL_BIN="$<TARGET_FILE:vdc-hil>")
add_dependencies(test_hil_stall vdc-hil vdc-sim-arm vdc-moduled vdc-master)
gtest_discover_tests(test_hil_stall TEST_PREFIX "hil." PROPERTIES LABELS hil RUN_SERIAL TRUE TIMEOUT 200)

# The soak figures (tools/vdc_hil/src/soak.hpp): the trend, the master-log reader and the bounds
# (label unit), and 6 modules for 20 s with --soak-check: no real-time loop allocates (label hil;
# needs root and fails without it instead of skipping: CI runs as root).
add_executable(test_hil_soak soak_test.cpp)
target_link_libraries(test_hil_soak PRIVATE vdc_hil_lib GTest::gtest_main)
target_compile_definitions(test_hil_soak PRIVATE VDC_HIL_BIN="$<TARGET_FILE:vdc-hil>")
add_dependencies(test_hil_soak vdc-hil vdc-sim-arm vdc-moduled vdc-master)
gtest_discover_tests(test_hil_soak TEST_PREFIX "unit." TEST_FILTER "SoakTrend.*:SoakMasterLog.*:SoakMemory.*:SoakBounds.*" PROPERTIES LABELS unit)
gtest_discover_tests(test_hil_soak TEST_PREFIX "hil." TEST_FILTER "SoakRun.*" PROPERTIES LABELS hil RUN_SERIAL TRUE
                     TIMEOUT 120)

# Set-point streaming (vdc-master --trajectory stream:SOCKET, docs/streaming.md): vdc-hil runs
# the arm, the test runs the Python example client (python3, standard library) against the
# socket; a streamed sine against the built-in one, a stream that stops, a set-point past a
# limit. Needs root and fails without it instead of skipping: CI runs as root. Four short runs.
add_executable(test_hil_stream stream_test.cpp)
target_link_libraries(test_hil_stream PRIVATE vdc_hil_lib GTest::gtest_main)
target_compile_definitions(test_hil_stream PRIVATE VDC_HIL_BIN="$<TARGET_FILE:vdc-hil>"
                           STREAM_SINE_PY="${PROJECT_SOURCE_DIR}/tools/vdc_stream/stream_sine.py")
add_dependencies(test_hil_stream vdc-hil vdc-sim-arm vdc-moduled vdc-master)
gtest_discover_tests(test_hil_stream TEST_PREFIX "hil." PROPERTIES LABELS hil RUN_SERIAL TRUE TIMEOUT 200)
