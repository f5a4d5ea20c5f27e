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

# VDCBUS_FUZZ: a clang build of the protocol decoders' libFuzzer targets only (see tests/fuzz).
option(VDCBUS_FUZZ "Build only the libFuzzer targets (needs clang)" OFF)

add_compile_options(-Wall -Wextra -Wpedantic)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(Threads REQUIRED)

enable_testing()

if(VDCBUS_FUZZ)
  add_subdirectory(core)
  add_subdirectory(protocol)
  add_subdirectory(tests/fuzz)
  return()
endif()

find_package(yaml-cpp REQUIRED)
find_package(CLI11 REQUIRED)
find_package(spdlog REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(GTest REQUIRED)

# Pure libraries first, then the I/O edges, then programs.
foreach(dir core protocol robot rt drivers module_daemon master tools bench tests)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
