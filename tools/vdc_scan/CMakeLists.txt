# vdc-scan: list the modules on a bus without enabling anything (docs/operator-tools.md).
find_package(nlohmann_json 3 REQUIRED)
add_executable(vdc-scan src/main.cpp)
target_link_libraries(vdc-scan PRIVATE vdc_station vdc_support vdc_rt nlohmann_json::nlohmann_json CLI11::CLI11)
