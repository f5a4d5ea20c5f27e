# vdc_robot: robot files (YAML) → vdc::RobotDescription, and back. I/O edge of the project.
file(GLOB _robot_src CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(vdc_robot STATIC ${_robot_src})
target_include_directories(vdc_robot PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
# vdc_support: the finite-number reader shared with the CSV readers.
# libsodium: the bus key file's random key and hex (key_file.cpp).
find_package(PkgConfig REQUIRED)
pkg_check_modules(SODIUM_R REQUIRED IMPORTED_TARGET libsodium)
target_link_libraries(vdc_robot PUBLIC vdc_core vdc_protocol yaml-cpp PRIVATE vdc_support PkgConfig::SODIUM_R)
set_target_properties(vdc_robot PROPERTIES POSITION_INDEPENDENT_CODE ON)
