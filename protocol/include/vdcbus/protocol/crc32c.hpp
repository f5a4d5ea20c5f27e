// CRC-32C (Castagnoli), table-driven: reflected polynomial 0x82F63B78, init and final XOR
// 0xFFFFFFFF. Check value: "123456789" → 0xE3069283 (docs/protocol.md §3.2).
#pragma once
#include <cstdint>
#include <span>

namespace vdc::proto {

// Continue a CRC over more bytes: crc32c_update(crc32c_init, a) then (…, b) equals crc32c(a‖b)
// after crc32c_final.
constexpr std::uint32_t crc32c_init = 0xFFFFFFFFu;
std::uint32_t crc32c_update(std::uint32_t state, std::span<const std::uint8_t> data);
constexpr std::uint32_t crc32c_final(std::uint32_t state) { return state ^ 0xFFFFFFFFu; }
inline std::uint32_t crc32c(std::span<const std::uint8_t> data) { return crc32c_final(crc32c_update(crc32c_init, data)); }

}  // namespace vdc::proto
