#include <gtest/gtest.h>

#include <cstring>

#include "vdcbus/protocol/crc32c.hpp"

using namespace vdc::proto;

TEST(Crc32c, CheckValue) {
    const char* s = "123456789";
    const std::span<const std::uint8_t> d(reinterpret_cast<const std::uint8_t*>(s), std::strlen(s));
    EXPECT_EQ(crc32c(d), 0xE3069283u);  // the CRC-32C catalogue check value
}

TEST(Crc32c, KnownVectors) {
    // RFC 3720 (iSCSI) B.4: 32 bytes of zeros → 0x8A9136AA, 32 bytes of 0xFF → 0x62A8AB43.
    std::array<std::uint8_t, 32> z{};
    EXPECT_EQ(crc32c(z), 0x8A9136AAu);
    z.fill(0xFF);
    EXPECT_EQ(crc32c(z), 0x62A8AB43u);
    EXPECT_EQ(crc32c({}), 0u);
}

TEST(Crc32c, IncrementalEqualsOneShot) {
    const char* s = "123456789";
    const std::span<const std::uint8_t> d(reinterpret_cast<const std::uint8_t*>(s), 9);
    std::uint32_t st = crc32c_update(crc32c_init, d.first(4));
    st = crc32c_update(st, d.subspan(4));
    EXPECT_EQ(crc32c_final(st), 0xE3069283u);
}

// The SSE4.2 path (8 bytes per instruction, then a byte tail) must equal the byte table for
// every length and alignment: lengths 0..300 cover empty, tail-only and multi-word inputs.
TEST(Crc32c, AcceleratedEqualsPortableForEveryLengthAndOffset) {
    std::array<std::uint8_t, 320> buf{};
    std::uint32_t x = 12345;
    for (auto& b : buf) b = static_cast<std::uint8_t>((x = x * 1103515245u + 12345u) >> 16);
    for (std::size_t off = 0; off < 8; ++off)
        for (std::size_t n = 0; n + off <= 300; ++n) {
            const std::span<const std::uint8_t> d(buf.data() + off, n);
            ASSERT_EQ(crc32c_update(crc32c_init, d), crc32c_update_portable(crc32c_init, d)) << "off " << off << " n " << n;
        }
}
