// vdc-budget arithmetic against hand-worked numbers (the working is in the comments).
#include <gtest/gtest.h>

#include "vdcbus/protocol/auth.hpp"
#include "vdcbus/protocol/budget.hpp"

using namespace vdc::proto;

TEST(Budget, FrameFormulas) {
    // Classic CAN 8 data bytes: 64 + 47 + floor(97/4) = 135 bits, the textbook worst case.
    EXPECT_EQ(can_classic_frame_bits(8), 135u);
    EXPECT_EQ(can_classic_frame_bits(0), 55u);  // 47 + floor(33/4)
    // CAN FD 64 bytes: nominal 17 + 4 stuff + 13 = 34; data 5 + 512 + (floor(533/4) - 4 = 129)
    // + 4 stuff count + 21 CRC + 7 fixed stuff = 678.
    EXPECT_EQ(canfd_frame_bits(64).nominal, 34u);
    EXPECT_EQ(canfd_frame_bits(64).data, 678u);
    // 16 bytes uses CRC-17 with 6 fixed stuff bits: 5 + 128 + (floor(149/4) - 4 = 33) + 4 + 17 + 6 = 193.
    EXPECT_EQ(canfd_frame_bits(16).data, 193u);
    EXPECT_EQ(eth_wire_bytes(22), 84u);   // padded to 46: 8 + 14 + 46 + 4 + 12
    EXPECT_EQ(eth_wire_bytes(430), 468u);
    EXPECT_DOUBLE_EQ(paper_bitrate(12, 200e-6), 76.8e6);  // seed IV-B
}

TEST(Budget, Ethernet100TwelveModulesAt1kHz) {
    // compact16, n = 12, B triggers C. Message bytes (header 16, CRC 4):
    //   A_REQUEST 16+2+4 = 22 → wire 8+14+46+4+12 = 84
    //   A_REPLY   16+5+4 = 25 → 84, ×12 = 1008
    //   B         16+2+12·34+4 = 430 → 8+14+430+4+12 = 468
    //   C_REPLY   16+14+4 = 34 → 84, ×12 = 1008
    //   D         16+2+12·4+4 = 70 → 108
    //   total 2676 byte times = 21408 bits = 214.08 us at 100 Mbit/s; share of 1 ms = 0.21408;
    //   max rate 1e6/214.08 = 4671.15 Hz.
    // Largest n at 1 kHz (12500 byte times): for 6 ≤ n ≤ 43, 84 + 84n + (60+34n) + 84n + (60+4n)
    //   = 204 + 206n; past 43 a second B frame adds 38 + 22 = 60: 264 + 206n ≤ 12500 → n = 59
    //   (12418), n = 60 gives 12624.
    const auto bus = parse_bus("eth100");
    ASSERT_TRUE(bus.ok());
    const auto r = compute_budget(bus.value, Profile::compact16, 12, 1000.0);
    ASSERT_TRUE(r.ok()) << to_string(r.error);
    const Budget& b = r.value;
    EXPECT_EQ(b.package_bytes[0], 5u);
    EXPECT_EQ(b.package_bytes[1], 34u);
    EXPECT_EQ(b.package_bytes[2], 14u);
    EXPECT_EQ(b.package_bytes[3], 4u);
    EXPECT_EQ(b.frames_per_cycle, 1u + 12 + 1 + 12 + 1);
    EXPECT_EQ(b.wire_bytes_per_cycle, 2676u);
    // Frame bytes (header + padded message): 60 + 12·60 + 444 + 12·60 + 84 = 2028.
    EXPECT_EQ(b.frame_bytes_per_cycle, 2028u);
    EXPECT_NEAR(b.wire_us_per_cycle, 214.08, 1e-9);
    EXPECT_NEAR(b.period_share, 0.21408, 1e-12);
    EXPECT_NEAR(b.max_rate_hz, 1e6 / 214.08, 1e-6);
    EXPECT_EQ(b.max_modules_at_rate, 59u);
    EXPECT_EQ(b.b.frames, 1u);
}

TEST(Budget, Ethernet1000) {
    // The same bytes at 1 Gbit/s: 21408 bits = 21.408 us.
    const auto r = compute_budget(parse_bus("eth1000").value, Profile::compact16, 12, 1000.0);
    ASSERT_TRUE(r.ok());
    EXPECT_NEAR(r.value.wire_us_per_cycle, 21.408, 1e-9);
}

TEST(Budget, ClassicCanOneModule) {
    // compact16, 1 module, 1 Mbit/s; each message cut into 7-byte segments + 1 header byte:
    //   A_REQUEST 22 B → lens 8,8,8,2: 3·135 + (16+47+floor(49/4)=12 → 75) = 480 bits
    //   A_REPLY   25 B → 8,8,8,5:      3·135 + (40+47+18 = 105)          = 510
    //   B         56 B → 8×8:          8·135                             = 1080
    //   C_REPLY   34 B → 8,8,8,8,7:    4·135 + (56+47+22 = 125)          = 665
    //   D         26 B → 8,8,8,6:      3·135 + (48+47+20 = 115)          = 520
    //   total 3255 bits = 3255 us: no module fits 1 kHz; max rate 1e6/3255 = 307.2 Hz.
    const auto bus = parse_bus("can:1M");
    ASSERT_TRUE(bus.ok());
    const auto r = compute_budget(bus.value, Profile::compact16, 1, 1000.0);
    ASSERT_TRUE(r.ok());
    EXPECT_NEAR(r.value.a_request.wire_us, 480, 1e-9);
    EXPECT_NEAR(r.value.b.wire_us, 1080, 1e-9);
    EXPECT_NEAR(r.value.wire_us_per_cycle, 3255, 1e-9);
    EXPECT_EQ(r.value.frames_per_cycle, 4u + 4 + 8 + 5 + 4);
    EXPECT_EQ(r.value.max_modules_at_rate, 0u);
    EXPECT_NEAR(r.value.max_rate_hz, 1e6 / 3255, 1e-9);
}

TEST(Budget, CanFdOneModule) {
    // compact16, 1 module, 1 Mbit/s arbitration, 5 Mbit/s data; one frame per message.
    // Nominal part of every frame 34 bits = 34 us. Data bits 5 + 8s + (floor((21+8s)/4) - 4) + 4 + CRC + FSB:
    //   A_REQUEST 22+1 → 24 B: 5+192+49+4+21+7 = 278 → 55.6 us → 89.6
    //   A_REPLY   25+1 → 32 B: 5+256+65+32     = 358 → 71.6    → 105.6
    //   B         56+1 → 64 B: 678                  → 135.6   → 169.6
    //   C_REPLY   34+1 → 48 B: 5+384+97+32     = 518 → 103.6   → 137.6
    //   D         26+1 → 32 B:                        71.6    → 105.6
    //   total 608.0 us.
    const auto bus = parse_bus("canfd:1M/5M");
    ASSERT_TRUE(bus.ok());
    EXPECT_DOUBLE_EQ(bus.value.bitrate, 1e6);
    EXPECT_DOUBLE_EQ(bus.value.data_bitrate, 5e6);
    const auto r = compute_budget(bus.value, Profile::compact16, 1, 1000.0);
    ASSERT_TRUE(r.ok());
    EXPECT_NEAR(r.value.b.wire_us, 169.6, 1e-9);
    EXPECT_NEAR(r.value.wire_us_per_cycle, 608.0, 1e-9);
    EXPECT_EQ(r.value.frames_per_cycle, 5u);
    EXPECT_EQ(r.value.frame_bytes_per_cycle, 24u + 32 + 64 + 48 + 32);
}

TEST(Budget, BadInput) {
    EXPECT_EQ(parse_bus("eth").error, Error::bad_field);
    EXPECT_EQ(parse_bus("eth0").error, Error::bad_field);
    EXPECT_EQ(parse_bus("eth1e3").error, Error::bad_field);
    EXPECT_EQ(parse_bus("eth400001").error, Error::bad_field);
    EXPECT_DOUBLE_EQ(parse_bus("eth10").value.bitrate, 10e6);  // any whole Mbit/s
    EXPECT_DOUBLE_EQ(parse_bus("eth10000").value.data_bitrate, 10e9);
    EXPECT_EQ(parse_bus("canfd:1M").error, Error::bad_field);
    EXPECT_EQ(parse_bus("can:2M").error, Error::bad_field);
    EXPECT_EQ(parse_bus("can:abc").error, Error::bad_field);
    EXPECT_EQ(compute_budget(parse_bus("eth100").value, Profile::compact16, 0, 1000).error, Error::bad_module_count);
    EXPECT_EQ(compute_budget(parse_bus("can:1M").value, Profile::compact16, 127, 1000).error, Error::bad_module_count);
    EXPECT_EQ(compute_budget(parse_bus("eth100").value, Profile::compact16, 2, -1).error, Error::bad_field);
}

// The keyed tag's 16 bytes in every message (--auth-tag 16): on CAN FD each module's B (56
// bytes, §6.1) no longer fits one 64-byte frame with its segment byte (56 + 16 + 1 > 64), so
// 12 modules take 12 frames more; on Ethernet every message grows by 16 bytes at most (the
// short ones only fill their padding), so the cycle grows by at most 27 × 16 byte times.
TEST(Budget, AuthTagBytesAreCounted) {
    const auto fd = parse_bus("canfd:1M/5M").value;
    const auto c0 = compute_budget(fd, Profile::compact16, 12, 100.0, 1.0, 0);
    const auto c16 = compute_budget(fd, Profile::compact16, 12, 100.0, 1.0, kAuthTagBytes);
    ASSERT_TRUE(c0.ok() && c16.ok());
    EXPECT_EQ(c16.value.tag_bytes, 16u);
    EXPECT_EQ(c16.value.frames_per_cycle, c0.value.frames_per_cycle + 12);
    EXPECT_EQ(c16.value.b.frames, 24u);
    EXPECT_GT(c16.value.wire_us_per_cycle, c0.value.wire_us_per_cycle);
    const auto eth = parse_bus("eth100").value;
    const auto e0 = compute_budget(eth, Profile::compact16, 12, 1000.0, 1.0, 0);
    const auto e16 = compute_budget(eth, Profile::compact16, 12, 1000.0, 1.0, kAuthTagBytes);
    ASSERT_TRUE(e0.ok() && e16.ok());
    EXPECT_EQ(e16.value.frames_per_cycle, e0.value.frames_per_cycle);
    EXPECT_GT(e16.value.frame_bytes_per_cycle, e0.value.frame_bytes_per_cycle);
    EXPECT_LE(e16.value.frame_bytes_per_cycle, e0.value.frame_bytes_per_cycle + 16 * e0.value.frames_per_cycle);
    EXPECT_EQ(compute_budget(eth, Profile::compact16, 12, 1000.0, 1.0, 256).error, Error::bad_tag);
}
