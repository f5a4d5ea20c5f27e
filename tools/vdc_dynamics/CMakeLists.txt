add_executable(vdc-dynamics main.cpp)
target_link_libraries(vdc-dynamics PRIVATE vdc_core vdc_robot vdc_support CLI11::CLI11)
