# libFuzzer targets (built only with -DVDCBUS_FUZZ=ON and clang: the top-level CMakeLists.txt
# compiles the libraries under ASan/UBSan with the fuzzer's coverage). One concept per file:
#   vdc_fuzz_decoders      every protocol decoder, CAN reassembly, the keyed tag
#   vdc_fuzz_robot_file    the robot-file reader and writer (bounds, round trip)
#   vdc_fuzz_module_node   ModuleNode::handle in the control cycle, with and without a bus key
#   vdc_fuzz_master_frames MasterNode::handle in a running cycle of a two-module virtual arm
# Each CTest test (label fuzz) runs one target for 60 s from its seeds and the minimized corpus
# committed in corpus/<target>/; new inputs go to the build dir. Any crash, leak, sanitizer
# report or broken invariant makes the exit status non-zero and leaves the input in the build
# dir (<target>-crash-...).
set(_fuzz_bin ${CMAKE_CURRENT_BINARY_DIR})
set(_fuzz_src ${CMAKE_CURRENT_SOURCE_DIR}/corpus)

function(vdc_fuzz_target name source)
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE ${ARGN})
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  target_compile_definitions(${name} PRIVATE VDCBUS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endfunction()

vdc_fuzz_target(vdc_fuzz_decoders fuzz_decoders.cpp vdc_protocol)
vdc_fuzz_target(vdc_fuzz_robot_file fuzz_robot_file.cpp vdc_robot)
vdc_fuzz_target(vdc_fuzz_module_node fuzz_module_node.cpp vdc_module_node vdc_robot)
target_include_directories(vdc_fuzz_module_node PRIVATE ${PROJECT_SOURCE_DIR}/tests/common)
find_package(orocos_kdl REQUIRED)
vdc_fuzz_target(vdc_fuzz_master_frames fuzz_master_frames.cpp vdc_master vdc_module_node vdc_robot
                vdc_rt_allocation_counter ${orocos_kdl_LIBRARIES})
target_include_directories(vdc_fuzz_master_frames PRIVATE ${PROJECT_SOURCE_DIR}/tests/common
                           ${PROJECT_SOURCE_DIR}/tests/master ${orocos_kdl_INCLUDE_DIRS})

# The generated seeds: docs/protocol.md's golden vectors for the decoders, cycles of the
# master's frames for the module node and of the modules' replies for the master.
add_executable(vdc_fuzz_seeds make_seeds.cpp)
target_link_libraries(vdc_fuzz_seeds PRIVATE vdc_protocol)
add_test(NAME fuzz_seed_corpus
         COMMAND vdc_fuzz_seeds ${PROJECT_SOURCE_DIR}/docs/protocol.md ${_fuzz_bin}/seeds)
set_tests_properties(fuzz_seed_corpus PROPERTIES LABELS fuzz FIXTURES_SETUP fuzz_corpus)

# name, then the read-only seed dirs after the committed corpus.
function(vdc_fuzz_test name target)
  file(MAKE_DIRECTORY ${_fuzz_bin}/corpus-${target})
  add_test(NAME ${name}
           COMMAND ${target} -max_total_time=60 -error_exitcode=1 -timeout=10 -rss_limit_mb=2048
                   -print_final_stats=1 -artifact_prefix=${_fuzz_bin}/${target}-
                   ${_fuzz_bin}/corpus-${target} ${_fuzz_src}/${target} ${ARGN})
  set_tests_properties(${name} PROPERTIES LABELS fuzz FIXTURES_REQUIRED fuzz_corpus TIMEOUT 300)
endfunction()
vdc_fuzz_test(fuzz_decoders vdc_fuzz_decoders ${_fuzz_bin}/seeds/decoders)
vdc_fuzz_test(fuzz_robot_file vdc_fuzz_robot_file ${PROJECT_SOURCE_DIR}/robots)
vdc_fuzz_test(fuzz_module_node vdc_fuzz_module_node ${_fuzz_bin}/seeds/module_node)
vdc_fuzz_test(fuzz_master_frames vdc_fuzz_master_frames ${_fuzz_bin}/seeds/master_frames)
