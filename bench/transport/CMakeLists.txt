# bench_transport_rtt: EthTransport round trip vs a bare AF_PACKET echo (run by bench/run.sh).
add_executable(bench_transport_rtt transport_rtt.cpp)
# Reuses the namespace scaffolding of the driver tests.
target_include_directories(bench_transport_rtt PRIVATE ${PROJECT_SOURCE_DIR}/tests/drivers)
target_link_libraries(bench_transport_rtt PRIVATE vdc_eth vdc_support CLI11::CLI11 Threads::Threads)
