cmake_minimum_required(VERSION 3.25)
project(vdcbus VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

# VDCBUS_FUZZ: the clang build of build-fuzz/ (./vdcbus build_fuzz): the libFuzzer targets of
# tests/fuzz and the pure unit tests, all under ASan and UBSan (see the branch below).
option(VDCBUS_FUZZ "Build the libFuzzer targets and the sanitized unit tests only (needs clang)" OFF)

add_compile_options(-Wall -Wextra -Wpedantic)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(Threads REQUIRED)

enable_testing()

find_package(yaml-cpp REQUIRED)
find_package(CLI11 REQUIRED)
find_package(spdlog REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(GTest REQUIRED)

if(VDCBUS_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "VDCBUS_FUZZ=ON needs clang (libFuzzer): configure with CC=clang CXX=clang++")
  endif()
  # Asserts on (no NDEBUG: Eigen's size checks catch bugs too) and line tables only: stack
  # traces name file:line, and the build stays short enough for CI.
  set(CMAKE_CXX_FLAGS_RELWITHDEBINFO "-O2 -gline-tables-only")
  set(CMAKE_C_FLAGS_RELWITHDEBINFO "-O2 -gline-tables-only")
  # Everything under ASan and UBSan, any report fatal; the libraries also carry the fuzzer's
  # coverage (fuzzer-no-link) so that the fuzzers steer into them. Only what the fuzz targets
  # and the unit tests below link is built (EXCLUDE_FROM_ALL).
  set(_sanitize -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
  add_compile_options(${_sanitize} -fsanitize=fuzzer-no-link)
  add_link_options(-fsanitize=address,undefined -fno-sanitize-recover=all)
  foreach(dir core protocol robot rt drivers module_daemon master tools/vdc_keygen)
    add_subdirectory(${dir} EXCLUDE_FROM_ALL)
  endforeach()
  # The unit tests (label unit: neither root nor a network) without the coverage hooks.
  set_property(DIRECTORY PROPERTY COMPILE_OPTIONS -Wall -Wextra -Wpedantic ${_sanitize})
  set(_sanitized_tests test_core test_protocol robot_file_test test_rt test_support test_module_daemon test_master)
  include(GoogleTest)
  foreach(dir core protocol robot rt support module_daemon master)
    add_subdirectory(tests/${dir} EXCLUDE_FROM_ALL)
  endforeach()
  add_custom_target(vdc_sanitized_unit_tests ALL)
  add_dependencies(vdc_sanitized_unit_tests ${_sanitized_tests})
  add_subdirectory(tests/fuzz)
  return()
endif()

# Pure libraries first, then the I/O edges, then programs.
foreach(dir core protocol robot rt drivers module_daemon master tools bench tests)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
