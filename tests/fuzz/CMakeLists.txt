# libFuzzer target for every protocol decoder (built only with -DVDCBUS_FUZZ=ON and clang).
# The seed corpus is made from the golden vectors in docs/protocol.md at test time.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "VDCBUS_FUZZ=ON needs clang (libFuzzer): configure with CC=clang CXX=clang++")
endif()
set(_fuzz_flags -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all)

add_executable(vdc_fuzz_decoders fuzz_decoders.cpp)
target_link_libraries(vdc_fuzz_decoders PRIVATE vdc_protocol)
target_compile_options(vdc_fuzz_decoders PRIVATE ${_fuzz_flags})
target_link_options(vdc_fuzz_decoders PRIVATE ${_fuzz_flags})

add_executable(vdc_fuzz_seeds make_seeds.cpp)
target_link_libraries(vdc_fuzz_seeds PRIVATE vdc_protocol)
target_compile_options(vdc_fuzz_seeds PRIVATE -fsanitize=address,undefined)
target_link_options(vdc_fuzz_seeds PRIVATE -fsanitize=address,undefined)

set(_corpus ${CMAKE_CURRENT_BINARY_DIR}/corpus)
add_test(NAME fuzz_seed_corpus
         COMMAND vdc_fuzz_seeds ${PROJECT_SOURCE_DIR}/docs/protocol.md ${_corpus})
set_tests_properties(fuzz_seed_corpus PROPERTIES LABELS fuzz FIXTURES_SETUP fuzz_corpus)
# Stops at 1e6 inputs or 120 s, whichever comes first: so it runs at least 1e6 inputs or
# at least 60 s. Any crash, leak, ASan or UBSan report makes the exit status non-zero.
add_test(NAME fuzz_decoders
         COMMAND vdc_fuzz_decoders -runs=1000000 -max_total_time=120 -error_exitcode=1 -timeout=10
                 -artifact_prefix=${CMAKE_CURRENT_BINARY_DIR}/ ${_corpus})
set_tests_properties(fuzz_decoders PROPERTIES LABELS fuzz FIXTURES_REQUIRED fuzz_corpus TIMEOUT 400)
