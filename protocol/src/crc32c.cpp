#include "vdcbus/protocol/crc32c.hpp"

#include <array>
#include <cstring>

#if defined(__x86_64__)
#include <nmmintrin.h>
#endif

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

std::uint32_t crc32c_table(std::uint32_t state, const std::uint8_t* p, std::size_t n) noexcept {
    for (std::size_t i = 0; i < n; ++i) state = kTable[(state ^ p[i]) & 0xFFu] ^ (state >> 8);
    return state;
}

#if defined(__x86_64__)
// SSE4.2's crc32 instruction computes exactly this polynomial (Castagnoli, reflected), 8 bytes
// per instruction: every module decodes a whole B frame each cycle, so this is on the hot path.
__attribute__((target("sse4.2"))) std::uint32_t crc32c_sse42(std::uint32_t state, const std::uint8_t* p,
                                                             std::size_t n) noexcept {
    std::uint64_t s = state;
    for (; n >= 8; n -= 8, p += 8) {
        std::uint64_t w;
        std::memcpy(&w, p, 8);  // unaligned load; x86 is little-endian, as the instruction expects
        s = _mm_crc32_u64(s, w);
    }
    auto s32 = static_cast<std::uint32_t>(s);
    for (; n > 0; --n, ++p) s32 = _mm_crc32_u8(s32, *p);
    return s32;
}

const bool kHaveSse42 = __builtin_cpu_supports("sse4.2");
#endif

thread_local std::uint64_t tl_crc_calls = 0;

}  // namespace

namespace detail {
std::uint64_t crc32c_calls_on_this_thread() noexcept { return tl_crc_calls; }
}  // namespace detail

std::uint32_t crc32c_update(std::uint32_t state, std::span<const std::uint8_t> data) {
    ++tl_crc_calls;
#if defined(__x86_64__)
    if (kHaveSse42) return crc32c_sse42(state, data.data(), data.size());
#endif
    return crc32c_table(state, data.data(), data.size());
}

std::uint32_t crc32c_update_portable(std::uint32_t state, std::span<const std::uint8_t> data) {
    return crc32c_table(state, data.data(), data.size());
}

}  // namespace vdc::proto
