# vdc_core: the VDC math (pure: no I/O, no threads, no clock).
file(GLOB _core_src CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(vdc_core STATIC ${_core_src})
target_include_directories(vdc_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(vdc_core PUBLIC Eigen3::Eigen)
set_target_properties(vdc_core PROPERTIES POSITION_INDEPENDENT_CODE ON LINKER_LANGUAGE CXX)
