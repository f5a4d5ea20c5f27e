#include "vdcbus/protocol/crc32c.hpp"

#include <array>

namespace vdc::proto {
namespace {

constexpr std::array<std::uint32_t, 256> make_table() {
    std::array<std::uint32_t, 256> t{};
    for (std::uint32_t i = 0; i < 256; ++i) {
        std::uint32_t c = i;
        for (int k = 0; k < 8; ++k) c = (c & 1u) ? (c >> 1) ^ 0x82F63B78u : (c >> 1);
        t[i] = c;
    }
    return t;
}
constexpr auto kTable = make_table();

}  // namespace

std::uint32_t crc32c_update(std::uint32_t state, std::span<const std::uint8_t> data) {
    for (const std::uint8_t b : data) state = kTable[(state ^ b) & 0xFFu] ^ (state >> 8);
    return state;
}

}  // namespace vdc::proto
