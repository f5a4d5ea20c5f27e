// CRC-32C (Castagnoli): reflected polynomial 0x82F63B78, init and final XOR 0xFFFFFFFF; SSE4.2
// instruction where the CPU has it, byte table otherwise.
#pragma once
#include <cstdint>
#include <span>

namespace vdc::proto {

// Continue a CRC over more bytes: crc32c_update(crc32c_init, a) then (…, b) equals crc32c(a‖b)
// after crc32c_final.
constexpr std::uint32_t crc32c_init = 0xFFFFFFFFu;
std::uint32_t crc32c_update(std::uint32_t state, std::span<const std::uint8_t> data);
// The byte-table version crc32c_update uses where the CPU has no SSE4.2 (tests compare the two).
std::uint32_t crc32c_update_portable(std::uint32_t state, std::span<const std::uint8_t> data);
constexpr std::uint32_t crc32c_final(std::uint32_t state) { return state ^ 0xFFFFFFFFu; }
inline std::uint32_t crc32c(std::span<const std::uint8_t> data) { return crc32c_final(crc32c_update(crc32c_init, data)); }

namespace detail {
// How many times crc32c_update ran on the calling thread (crc32c_update_portable is not
// counted). Only for tests that prove a receive path computes each frame's CRC once; per
// thread, so the count costs one unshared increment and concurrent users do not race.
std::uint64_t crc32c_calls_on_this_thread() noexcept;
}  // namespace detail

}  // namespace vdc::proto
