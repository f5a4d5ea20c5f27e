# vdc_rt: real-time support shared by vdc-master and vdc-moduled (SPSC log ring, RT set-up).
add_library(vdc_rt STATIC src/realtime.cpp)
target_include_directories(vdc_rt PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(vdc_rt PUBLIC Threads::Threads)
# Link into test binaries only: counts heap allocations per thread (AllocationGuard).
add_library(vdc_rt_allocation_counter OBJECT src/allocation_counter.cpp)
target_include_directories(vdc_rt_allocation_counter PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
