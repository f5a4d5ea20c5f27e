# vdc-master: the real-time master (docs/master.md). vdc_master holds everything but main()
# so tests/master can step MasterNode against real module nodes in virtual time.
find_package(orocos_kdl REQUIRED)
# vdc_stream_client: the client library of --trajectory stream:SOCKET (docs/streaming.md), its
# public header vdcbus/stream/stream_client.hpp; the wire format (stream_protocol) is shared
# with the master's socket thread.
add_library(vdc_stream_client STATIC src/stream_protocol.cpp src/stream_client.cpp)
target_include_directories(vdc_stream_client PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(vdc_stream_client PUBLIC vdc_core fmt::fmt)
add_library(vdc_master STATIC
  src/trajectory.cpp src/trajectory_csv.cpp src/statistics.cpp src/descriptor_compare.cpp
  src/pid_law.cpp src/ctc_law.cpp src/startup.cpp src/control_cycle.cpp src/master_node.cpp
  src/master_recovery.cpp src/replacement.cpp
  src/log_writer.cpp src/status_server.cpp src/master_run.cpp src/bus_budget.cpp
  # --trajectory stream:SOCKET (docs/streaming.md)
  src/stream_check.cpp src/stream_follower.cpp src/stream_server.cpp src/stream_feed.cpp)
target_include_directories(vdc_master PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include ${orocos_kdl_INCLUDE_DIRS})
target_link_libraries(vdc_master PUBLIC vdc_stream_client vdc_core vdc_protocol vdc_robot vdc_rt vdc_transport
                      ${orocos_kdl_LIBRARIES} fmt::fmt Threads::Threads)
add_executable(vdc-master src/main.cpp)
# The allocation counter: the summary's rt_allocations counts the real-time loop's heap
# allocations (one thread-local increment per operator new, docs/results.md "Soak").
target_link_libraries(vdc-master PRIVATE vdc_master vdc_eth vdc_can vdc_rt_allocation_counter CLI11::CLI11)
