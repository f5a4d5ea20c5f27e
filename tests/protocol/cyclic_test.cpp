// Round trips of Communications A-D: decode(encode(x)) is x quantized, within half a step.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "vdcbus/protocol/cyclic.hpp"
#include "vdcbus/protocol/quantize.hpp"

using namespace vdc;
using namespace vdc::proto;

namespace {

ProtocolConfig config(Profile p) {
    ProtocolConfig c;
    c.profile = p;
    return c;
}

// The tolerance for one field: compact16 decodes to within step/2 (round to nearest); the
// extra 1e-12 relative covers the double arithmetic of v/S·32767 and back. full32: float32
// rounding, |v|·2^-24 (half an ulp).
double tol(Profile p, double scale, std::int32_t max_code, double v) {
    if (p == Profile::compact16) return quantization_step(scale, max_code) / 2 * (1 + 1e-9);
    return std::abs(v) * std::ldexp(1.0, -24) + 1e-45;
}

struct Rand {
    std::mt19937_64 g{12345};
    double in(double s) { return std::uniform_real_distribution<double>(-s, s)(g); }
};

CommB random_b(Rand& r, const WireScales& s) {
    CommB b;
    for (int i = 0; i < 6; ++i) {
        b.velocity[i] = r.in(i < 3 ? s.linear_velocity : s.angular_velocity);
        b.required_velocity[i] = r.in(i < 3 ? s.linear_velocity : s.angular_velocity);
        b.required_acceleration[i] = r.in(50.0);
    }
    b.required_joint_velocity = r.in(s.joint_velocity);
    for (int i = 0; i < 3; ++i) b.gravity_up[i] = r.in(s.gravity);
    b.required_joint_acceleration = r.in(30.0);
    b.has_required_acceleration = true;
    return b;
}

void expect_b_near(const CommB& got, const CommB& want, Profile p, const WireScales& s) {
    for (int i = 0; i < 6; ++i) {
        const double sc = i < 3 ? s.linear_velocity : s.angular_velocity;
        EXPECT_NEAR(got.velocity[i], want.velocity[i], tol(p, sc, kMaxCode16, want.velocity[i]));
        EXPECT_NEAR(got.required_velocity[i], want.required_velocity[i], tol(p, sc, kMaxCode16, want.required_velocity[i]));
    }
    EXPECT_NEAR(got.required_joint_velocity, want.required_joint_velocity,
                tol(p, s.joint_velocity, kMaxCode16, want.required_joint_velocity));
    for (int i = 0; i < 3; ++i)
        EXPECT_NEAR(got.gravity_up[i], want.gravity_up[i], tol(p, s.gravity, kMaxCode16, want.gravity_up[i]));
    if (p == Profile::full32) {
        ASSERT_TRUE(got.has_required_acceleration);
        for (int i = 0; i < 6; ++i)
            EXPECT_NEAR(got.required_acceleration[i], want.required_acceleration[i], tol(p, 1, 1, want.required_acceleration[i]));
        EXPECT_NEAR(got.required_joint_acceleration, want.required_joint_acceleration,
                    tol(p, 1, 1, want.required_joint_acceleration));
    } else {
        EXPECT_FALSE(got.has_required_acceleration);  // re-created in the module (seed IV-B)
    }
}

class Cyclic : public ::testing::TestWithParam<Profile> {};

}  // namespace

TEST_P(Cyclic, PackageSizesWithinSeedLimit) {
    const Profile p = GetParam();
    if (p == Profile::compact16) {
        // Seed IV-B: a uniform 40-byte package suffices; ours include the 2-byte module header.
        for (auto x : {Exchange::A, Exchange::B, Exchange::C, Exchange::D}) EXPECT_LE(package_bytes(x, p), 40u);
        EXPECT_EQ(package_bytes(Exchange::A, p), 5u);
        EXPECT_EQ(package_bytes(Exchange::B, p), 34u);
        EXPECT_EQ(package_bytes(Exchange::C, p), 14u);
        EXPECT_EQ(package_bytes(Exchange::D, p), 4u);
    } else {
        EXPECT_EQ(package_bytes(Exchange::A, p), 10u);
        EXPECT_EQ(package_bytes(Exchange::B, p), 94u);
        EXPECT_EQ(package_bytes(Exchange::C, p), 26u);
        EXPECT_EQ(package_bytes(Exchange::D, p), 6u);
    }
}

TEST_P(Cyclic, ARequestRoundTrip) {
    const ProtocolConfig cfg = config(GetParam());
    std::array<std::uint8_t, 64> buf{};
    const Encoded e = encode_a_request(buf, cfg, {77, 9, 2}, 1, 12);
    ASSERT_TRUE(e.ok());
    EXPECT_EQ(e.length, message_length(2));
    const auto d = decode_a_request(std::span(buf).first(e.length), cfg);
    ASSERT_TRUE(d.ok()) << to_string(d.error);
    EXPECT_EQ(d.value.first, 1);
    EXPECT_EQ(d.value.count, 12);
    EXPECT_EQ(d.value.header.cycle, 77u);
    EXPECT_EQ(d.value.header.session, 9);
    EXPECT_EQ(d.value.header.status, 2);
}

TEST_P(Cyclic, AReplyRoundTrip) {
    const Profile p = GetParam();
    const ProtocolConfig cfg = config(p);
    Rand r;
    for (int t = 0; t < 200; ++t) {
        CommA a;
        a.joint_position = r.in(cfg.scales.position);
        a.joint_velocity = r.in(cfg.scales.joint_velocity);
        a.has_joint_velocity = true;
        std::array<std::uint8_t, 64> buf{};
        const Encoded e = encode_a_reply(buf, cfg, {std::uint32_t(t), 5, 0}, 3, kPkgEnabled, a);
        ASSERT_TRUE(e.ok());
        EXPECT_EQ(e.saturated, 0u);
        const auto d = decode_a_reply(std::span(buf).first(e.length), cfg);
        ASSERT_TRUE(d.ok()) << to_string(d.error);
        EXPECT_EQ(d.value.address, 3);
        EXPECT_EQ(d.value.status, kPkgEnabled);
        EXPECT_NEAR(d.value.value.joint_position, a.joint_position, tol(p, cfg.scales.position, kMaxCode24, a.joint_position));
        if (p == Profile::full32) {
            EXPECT_TRUE(d.value.value.has_joint_velocity);
            EXPECT_NEAR(d.value.value.joint_velocity, a.joint_velocity, tol(p, 1, 1, a.joint_velocity));
        } else {
            EXPECT_FALSE(d.value.value.has_joint_velocity);  // differentiated in the master (seed IV-B)
        }
    }
}

TEST_P(Cyclic, BRoundTripEveryModule) {
    const Profile p = GetParam();
    const ProtocolConfig cfg = config(p);
    Rand r;
    std::vector<CommB> in(12);
    for (auto& b : in) b = random_b(r, cfg.scales);
    std::array<std::uint8_t, 1500> buf{};
    const Encoded e = encode_b(buf, cfg, {1000, 7, 2}, 1, in);
    ASSERT_TRUE(e.ok()) << to_string(e.error);
    EXPECT_EQ(e.length, message_length(2 + 12 * package_bytes(Exchange::B, p)));
    EXPECT_EQ(e.saturated, 0u);
    const auto msg = std::span<const std::uint8_t>(buf).first(e.length);
    for (std::uint8_t k = 1; k <= 12; ++k) {
        const auto d = decode_b_for(msg, cfg, k);
        ASSERT_TRUE(d.ok()) << to_string(d.error);
        EXPECT_EQ(d.value.address, k);
        EXPECT_EQ(d.value.header.cycle, 1000u);
        expect_b_near(d.value.value, in[k - 1], p, cfg.scales);
    }
    EXPECT_EQ(decode_b_for(msg, cfg, 13).error, Error::not_addressed);
    std::array<BPackage, 12> all{};
    const auto a = decode_b_all(msg, cfg, all);
    ASSERT_TRUE(a.ok());
    EXPECT_EQ(a.value, 12u);
    expect_b_near(all[11].value, in[11], p, cfg.scales);
}

TEST_P(Cyclic, BSplitsPastTheMtu) {
    const Profile p = GetParam();
    const ProtocolConfig cfg = config(p);
    const std::size_t per = max_packages_per_message(Exchange::B, p);
    // (1500 - 16 header - 2 range - 4 CRC) / package bytes: 1478/34 = 43, 1478/94 = 15.
    EXPECT_EQ(per, p == Profile::compact16 ? 43u : 15u);
    Rand r;
    std::vector<CommB> in(per + 3);
    for (auto& b : in) b = random_b(r, cfg.scales);
    std::array<std::uint8_t, 1500> f1{}, f2{};
    EXPECT_EQ(encode_b(f1, cfg, {}, 1, in).error, Error::bad_module_count);  // one too many per frame
    const Encoded e1 = encode_b(f1, cfg, {}, 1, std::span(in).first(per));
    const Encoded e2 = encode_b(f2, cfg, {}, std::uint8_t(per + 1), std::span(in).subspan(per));
    ASSERT_TRUE(e1.ok() && e2.ok());
    EXPECT_LE(e1.length, 1500u);
    const std::uint8_t k = std::uint8_t(per + 2);
    EXPECT_EQ(decode_b_for(std::span(f1).first(e1.length), cfg, k).error, Error::not_addressed);
    const auto d = decode_b_for(std::span(f2).first(e2.length), cfg, k);
    ASSERT_TRUE(d.ok());
    expect_b_near(d.value.value, in[k - 1], p, cfg.scales);
}

TEST_P(Cyclic, CReplyRoundTrip) {
    const Profile p = GetParam();
    const ProtocolConfig cfg = config(p);
    Rand r;
    CommC c;
    for (int i = 0; i < 6; ++i) c.required_net_force[i] = r.in(i < 3 ? cfg.scales.force : cfg.scales.moment);
    std::array<std::uint8_t, 64> buf{};
    const Encoded e = encode_c_reply(buf, cfg, {5, 1, 2}, 4, 0, c);
    ASSERT_TRUE(e.ok());
    const auto d = decode_c_reply(std::span(buf).first(e.length), cfg);
    ASSERT_TRUE(d.ok()) << to_string(d.error);
    EXPECT_EQ(d.value.address, 4);
    for (int i = 0; i < 6; ++i) {
        const double sc = i < 3 ? cfg.scales.force : cfg.scales.moment;
        EXPECT_NEAR(d.value.value.required_net_force[i], c.required_net_force[i], tol(p, sc, kMaxCode16, c.required_net_force[i]));
    }
}

TEST_P(Cyclic, DRoundTrip) {
    const Profile p = GetParam();
    const ProtocolConfig cfg = config(p);
    Rand r;
    std::vector<CommD> in(12);
    for (auto& d : in) d.projection_torque = r.in(cfg.scales.torque);
    std::array<std::uint8_t, 200> buf{};
    const Encoded e = encode_d(buf, cfg, {}, 1, in);
    ASSERT_TRUE(e.ok());
    for (std::uint8_t k = 1; k <= 12; ++k) {
        const auto d = decode_d_for(std::span(buf).first(e.length), cfg, k);
        ASSERT_TRUE(d.ok());
        EXPECT_NEAR(d.value.value.projection_torque, in[k - 1].projection_torque,
                    tol(p, cfg.scales.torque, kMaxCode16, in[k - 1].projection_torque));
    }
}

TEST(CyclicCompact16, HalfStepBoundIsTight) {
    // Values exactly between two codes decode half a step away: the bound cannot be smaller.
    const ProtocolConfig cfg = config(Profile::compact16);
    const double step = quantization_step(cfg.scales.torque, kMaxCode16);
    const std::array<CommD, 1> in{CommD{100.5 * step}};
    std::array<std::uint8_t, 64> buf{};
    const Encoded e = encode_d(buf, cfg, {}, 1, in);
    const auto d = decode_d_for(std::span(buf).first(e.length), cfg, 1);
    ASSERT_TRUE(d.ok());
    EXPECT_NEAR(std::abs(d.value.value.projection_torque - in[0].projection_torque), step / 2, step * 1e-6);
}

TEST_P(Cyclic, SaturationClampsFlagsAndCounts) {
    const Profile p = GetParam();
    const ProtocolConfig cfg = config(p);
    const double big = p == Profile::compact16 ? 1e3 : 1e300;  // beyond S, or beyond FLT_MAX
    std::array<CommB, 2> in{};
    in[0].velocity[0] = big;                                   // clamps to +S
    in[0].required_velocity[4] = -big;                         // clamps to -S
    in[0].gravity_up[2] = std::numeric_limits<double>::quiet_NaN();  // → 0
    in[1].required_joint_velocity = 1.0;                       // in range: not flagged
    std::array<std::uint8_t, 400> buf{};
    const Encoded e = encode_b(buf, cfg, {}, 1, in);
    ASSERT_TRUE(e.ok());
    EXPECT_EQ(e.saturated, 3u);
    const auto msg = std::span<const std::uint8_t>(buf).first(e.length);
    const auto d1 = decode_b_for(msg, cfg, 1);
    const auto d2 = decode_b_for(msg, cfg, 2);
    ASSERT_TRUE(d1.ok() && d2.ok());
    EXPECT_TRUE(d1.value.status & kPkgSaturated);
    EXPECT_FALSE(d2.value.status & kPkgSaturated);
    EXPECT_TRUE(d1.value.header.status & kStatusSaturated);
    const double lim = p == Profile::compact16 ? cfg.scales.linear_velocity : double(std::numeric_limits<float>::max());
    const double alim = p == Profile::compact16 ? cfg.scales.angular_velocity : double(std::numeric_limits<float>::max());
    EXPECT_DOUBLE_EQ(d1.value.value.velocity[0], lim);  // clamped to full scale, not wrapped to negative
    EXPECT_DOUBLE_EQ(d1.value.value.required_velocity[4], -alim);
    EXPECT_EQ(d1.value.value.gravity_up[2], 0.0);

    CommA a;
    a.joint_position = p == Profile::compact16 ? -100.0 : -std::numeric_limits<double>::infinity();
    const Encoded ea = encode_a_reply(buf, cfg, {}, 1, 0, a);
    EXPECT_EQ(ea.saturated, 1u);
    const auto da = decode_a_reply(std::span(buf).first(ea.length), cfg);
    ASSERT_TRUE(da.ok());
    EXPECT_TRUE(da.value.status & kPkgSaturated);
    EXPECT_LT(da.value.value.joint_position, 0.0);
}

INSTANTIATE_TEST_SUITE_P(Profiles, Cyclic, ::testing::Values(Profile::compact16, Profile::full32),
                         [](const auto& i) { return i.param == Profile::compact16 ? "compact16" : "full32"; });

TEST(CycleCounter, SerialNumberArithmetic) {
    EXPECT_TRUE(cycle_newer(1, 0));
    EXPECT_FALSE(cycle_newer(0, 1));
    EXPECT_FALSE(cycle_newer(5, 5));
    EXPECT_TRUE(cycle_newer(0, 0xFFFFFFFFu));    // across the wrap
    EXPECT_TRUE(cycle_newer(3, 0xFFFFFFF0u));
    EXPECT_FALSE(cycle_newer(0xFFFFFFF0u, 3));
    EXPECT_TRUE(cycle_newer(0x7FFFFFFFu, 0));    // 2^31 - 1 ahead: still newer
    EXPECT_FALSE(cycle_newer(0x80000000u, 0));   // 2^31 ahead: ambiguous, not newer
}
