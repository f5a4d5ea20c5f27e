// Drive units <-> SI at the joint: known values, round trips to the encoder's resolution, the
// direction's sign, saturation, and the checks of the parameters.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "vdcbus/canopen/si_scaling.hpp"

using namespace vdc::canopen;

namespace {
Cia402Scaling scaling(int direction = 1) {
    Cia402Scaling s;
    s.counts_per_revolution = 131072;  // 17-bit encoder
    s.gear_ratio = 100;
    s.position_offset = 0.25;
    s.direction = direction;
    s.rated_torque = 1.27;  // N·m at the motor
    return s;
}
constexpr double kPi = std::numbers::pi;
}  // namespace

TEST(SiScaling, KnownValues) {
    const Cia402Scaling s = scaling();
    EXPECT_DOUBLE_EQ(position_rad(s, 0), 0.25);
    EXPECT_DOUBLE_EQ(position_rad(s, 13107200), 0.25 + 2 * kPi);  // one joint revolution
    EXPECT_DOUBLE_EQ(velocity_rad_s(s, 13107200), 2 * kPi);
    EXPECT_DOUBLE_EQ(torque_nm(s, 1000), 127.0);  // rated torque × gear
    EXPECT_DOUBLE_EQ(torque_nm(s, -10), -1.27);
    EXPECT_EQ(torque_per_mille(s, 127.0), 1000);
    EXPECT_EQ(torque_per_mille(s, 2.5), 20);  // 2.5 / 0.127 = 19.69 → 20
    EXPECT_DOUBLE_EQ(torque_resolution(s), 0.127);
    EXPECT_DOUBLE_EQ(position_resolution(s), 2 * kPi / 13107200);
}

TEST(SiScaling, DirectionFlipsEverySign) {
    const Cia402Scaling s = scaling(-1);
    EXPECT_DOUBLE_EQ(position_rad(s, 13107200), 0.25 - 2 * kPi);
    EXPECT_DOUBLE_EQ(velocity_rad_s(s, 1000), -velocity_rad_s(scaling(), 1000));
    EXPECT_EQ(torque_per_mille(s, 2.54), -20);
    EXPECT_DOUBLE_EQ(torque_nm(s, -20), 2.54);
    EXPECT_EQ(position_counts(s, 0.25 + 1.0), -position_counts(scaling(), 0.25 + 1.0));
}

TEST(SiScaling, RoundTripsWithinHalfAnIncrement) {
    for (int dir : {1, -1}) {
        const Cia402Scaling s = scaling(dir);
        const double res = position_resolution(s);
        for (double q = -3.0; q <= 3.0; q += 0.0137) {
            const double back = position_rad(s, position_counts(s, q));
            EXPECT_LE(std::abs(back - q), 0.5 * res + 1e-12) << q;
            const double w = q * 2;
            EXPECT_LE(std::abs(velocity_rad_s(s, velocity_counts(s, w)) - w), 0.5 * res + 1e-12);
            const double tau = q * 30;
            EXPECT_LE(std::abs(torque_nm(s, torque_per_mille(s, tau)) - tau), 0.5 * torque_resolution(s) + 1e-12);
        }
        for (std::int32_t c : {-2000000000, -1, 0, 1, 77777, 2000000000})
            EXPECT_EQ(position_counts(s, position_rad(s, c)), c);
        for (std::int16_t t : {-32768, -1, 0, 1, 999, 32767}) EXPECT_EQ(torque_per_mille(s, torque_nm(s, t)), t);
    }
}

TEST(SiScaling, SaturatesAtTheIntegerRange) {
    const Cia402Scaling s = scaling();
    EXPECT_EQ(torque_per_mille(s, 1e9), 32767);
    EXPECT_EQ(torque_per_mille(s, -1e9), -32768);
    EXPECT_EQ(position_counts(s, 1e9), 2147483647);
    EXPECT_EQ(velocity_counts(s, -1e12), -2147483647 - 1);
    EXPECT_EQ(torque_per_mille(s, std::nan("")), 0);
}

TEST(SiScaling, ChecksNameTheField) {
    EXPECT_EQ(check_scaling(scaling()), "");
    Cia402Scaling s = scaling();
    s.counts_per_revolution = 0;
    EXPECT_NE(check_scaling(s).find("counts_per_revolution"), std::string::npos);
    s = scaling();
    s.gear_ratio = -2;
    EXPECT_NE(check_scaling(s).find("gear_ratio"), std::string::npos);
    s = scaling();
    s.direction = 0;
    EXPECT_NE(check_scaling(s).find("direction"), std::string::npos);
    s = scaling();
    s.rated_torque = 0;
    EXPECT_NE(check_scaling(s).find("rated_torque"), std::string::npos);
    s = scaling();
    s.position_offset = INFINITY;
    EXPECT_NE(check_scaling(s).find("position_offset"), std::string::npos);
}
