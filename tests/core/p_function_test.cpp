#include <gtest/gtest.h>

#include <random>

#include "vdcbus/core/p_function.hpp"

using namespace vdc;

namespace {
ParameterBounds<4> bounds() {
    ParameterBounds<4> b;
    b.lower << -1.0, 0.0, 0.5, -2.0;
    b.upper << 1.0, 0.1, 0.6, 2.0;
    b.update_gain << 10.0, 5.0, 1.0, 100.0;
    return b;
}
}  // namespace

TEST(PFunction, NeverLeavesItsBounds) {
    std::mt19937 rng(5);
    std::normal_distribution<double> big(0.0, 100.0);
    const auto b = bounds();
    Theta4 est(0.0, 0.05, 0.55, 0.0);
    for (int i = 0; i < 100000; ++i) {
        Theta4 s(big(rng), big(rng), big(rng), big(rng));
        p_function_update<4>(est, s, b, 1e-3);
        for (int j = 0; j < 4; ++j) {
            ASSERT_GE(est(j), b.lower(j));
            ASSERT_LE(est(j), b.upper(j));
        }
    }
}

TEST(PFunction, StopsAtABoundOnlyWhenSPushesOutward) {
    const auto b = bounds();
    Theta4 est = b.lower;  // every parameter on its lower bound
    // s ≤ 0 pushes outward at the lower bound: κ = 0, no motion.
    p_function_update<4>(est, Theta4(-1, -1, -1, -1), b, 1e-3);
    EXPECT_EQ(est, b.lower);
    // s > 0 points inward: the estimate moves by exactly ρ s Δt.
    p_function_update<4>(est, Theta4(1, 1, 1, 1), b, 1e-3);
    for (int j = 0; j < 4; ++j) EXPECT_DOUBLE_EQ(est(j), b.lower(j) + b.update_gain(j) * 1e-3);

    est = b.upper;
    p_function_update<4>(est, Theta4(2, 2, 2, 2), b, 1e-3);
    EXPECT_EQ(est, b.upper);
    p_function_update<4>(est, Theta4(-2, -2, -2, -2), b, 1e-3);
    for (int j = 0; j < 4; ++j) EXPECT_DOUBLE_EQ(est(j), b.upper(j) - 2.0 * b.update_gain(j) * 1e-3);
}

TEST(PFunction, InteriorStepIsRhoSDt) {
    const auto b = bounds();
    Theta4 est(0.0, 0.05, 0.55, 0.0);
    const Theta4 start = est;
    const Theta4 s(0.3, -0.2, 0.1, -0.4);
    p_function_update<4>(est, s, b, 1e-3);
    for (int j = 0; j < 4; ++j) EXPECT_DOUBLE_EQ(est(j), start(j) + b.update_gain(j) * s(j) * 1e-3);
}

TEST(PFunction, ZeroGainIsAFixedParameterController) {
    auto b = bounds();
    b.update_gain.setZero();
    Theta4 est(0.2, 0.05, 0.55, 1.0);
    const Theta4 start = est;
    p_function_update<4>(est, Theta4(1e6, -1e6, 1e6, -1e6), b, 1e-3);
    EXPECT_EQ(est, start);
}

TEST(PFunction, BoundsAroundUseTheFloorForZeroParameters) {
    const Theta4 initial(0.0, 2.0, -1.0, 0.0), floor(0.1, 0.1, 0.1, 0.1);
    const auto b = bounds_around<4>(initial, floor, 0.5, 3.0);
    EXPECT_DOUBLE_EQ(b.lower(0), -0.05);
    EXPECT_DOUBLE_EQ(b.upper(0), 0.05);
    EXPECT_DOUBLE_EQ(b.lower(1), 1.0);
    EXPECT_DOUBLE_EQ(b.upper(1), 3.0);
    EXPECT_DOUBLE_EQ(b.lower(2), -1.5);
    EXPECT_DOUBLE_EQ(b.upper(2), -0.5);
    EXPECT_DOUBLE_EQ(b.update_gain(3), 3.0);
}
