# vdc-budget: bytes and wire time of one VDC cycle on a given bus (arithmetic in protocol/budget.hpp).
add_executable(vdc-budget main.cpp)
target_link_libraries(vdc-budget PRIVATE vdc_protocol vdc_support CLI11::CLI11)
