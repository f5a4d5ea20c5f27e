# vdc_protocol: wire format of the four exchanges and management (pure codecs, no I/O).
# Spec: docs/protocol.md. src/profile_names.cpp: the profile names of config.hpp.
file(GLOB _proto_src CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(vdc_protocol STATIC ${_proto_src})
target_include_directories(vdc_protocol PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
# libsodium: the keyed BLAKE2b of the authentication tag (auth.hpp).
find_package(PkgConfig REQUIRED)
pkg_check_modules(SODIUM_P REQUIRED IMPORTED_TARGET libsodium)
target_link_libraries(vdc_protocol PUBLIC vdc_core PRIVATE PkgConfig::SODIUM_P)
target_include_directories(vdc_protocol PRIVATE ${PROJECT_SOURCE_DIR}/rt/include)  # support/bit_names.hpp
set_target_properties(vdc_protocol PROPERTIES POSITION_INDEPENDENT_CODE ON)
if(VDCBUS_FUZZ)
  # Coverage and sanitizers for the code under fuzz (tests/fuzz links the fuzzer runtime).
  target_compile_options(vdc_protocol PRIVATE -fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=all)
endif()
