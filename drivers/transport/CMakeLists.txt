# vdc_transport: the transport interface (drivers/transport/include) and the in-process
# loopback transport used by unit tests and vdc-dynamics.
add_library(vdc_transport STATIC src/transport.cpp src/loopback.cpp src/netns.cpp src/wait_set.cpp src/bus_spec.cpp)
target_include_directories(vdc_transport PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
# vdc_rt: the one clock (rt::now_ns) that deadlines are measured on.
target_link_libraries(vdc_transport PUBLIC vdc_rt Threads::Threads)
set_target_properties(vdc_transport PROPERTIES POSITION_INDEPENDENT_CODE ON)
