# bench_auth_tag: what a keyed authentication tag costs per frame, for the candidate
# primitives libsodium offers, against the CRC-32C every frame already carries (bench/run.sh).
find_package(benchmark REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(SODIUM_B REQUIRED IMPORTED_TARGET libsodium)
add_executable(bench_auth_tag auth_tag.cpp)
target_link_libraries(bench_auth_tag PRIVATE vdc_protocol vdc_support benchmark::benchmark PkgConfig::SODIUM_B
                      nlohmann_json::nlohmann_json)
