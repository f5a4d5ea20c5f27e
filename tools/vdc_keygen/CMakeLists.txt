# vdc-keygen: make a bus key file, or show which key a file holds (docs/security.md, "Keys").
add_executable(vdc-keygen main.cpp)
target_link_libraries(vdc-keygen PRIVATE vdc_robot vdc_support CLI11::CLI11)
