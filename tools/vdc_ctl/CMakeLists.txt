# vdc-ctl: one management command to one module or all, and a running master's status
# (docs/operator-tools.md).
find_package(nlohmann_json 3 REQUIRED)
add_executable(vdc-ctl src/main.cpp src/status_client.cpp)
target_link_libraries(vdc-ctl PRIVATE vdc_station vdc_support vdc_rt nlohmann_json::nlohmann_json CLI11::CLI11)
