// The per-cycle block forms of spatial.hpp and rigid_body.hpp against the 6×6 (and 6×13)
// products they replace. Both sides are a few dozen products of O(1) numbers, so agreement
// to 1e-13 relative is round-off; a wrong sign or index is off by O(1).
#include <gtest/gtest.h>

#include "random_robot.hpp"
#include "vdcbus/core/rigid_body.hpp"
#include "vdcbus/core/spatial.hpp"

using namespace vdc;

namespace {
constexpr double kTol = 1e-13;
}

TEST(SpatialBlockForm, VelocityToChildIsUTransposeTimesV) {
    test::RobotGenerator gen(11);
    for (int trial = 0; trial < 1000; ++trial) {
        const Pose b_in_a = gen.pose(0.5);
        const Vec6 v = gen.vec6(-3, 3);
        const Vec6 want = force_transform(b_in_a).transpose() * v;
        EXPECT_LE((velocity_to_child(b_in_a, v) - want).norm(), kTol * (1.0 + want.norm())) << "trial " << trial;
    }
}

TEST(SpatialBlockForm, ForceToParentIsUTimesF) {
    test::RobotGenerator gen(12);
    for (int trial = 0; trial < 1000; ++trial) {
        const Pose b_in_a = gen.pose(0.5);
        const Vec6 f = gen.vec6(-50, 50);
        const Vec6 want = force_transform(b_in_a) * f;
        EXPECT_LE((force_to_parent(b_in_a, f) - want).norm(), kTol * (1.0 + want.norm())) << "trial " << trial;
    }
}

TEST(SpatialBlockForm, JointOmegaTimesIsOmegaOfZQdTimesX) {
    test::RobotGenerator gen(13);
    for (int trial = 0; trial < 1000; ++trial) {
        const double qd = gen.uniform(-5, 5);
        const Vec6 x = gen.vec6(-3, 3);
        const Vec6 want = omega_operator(Vec3(0, 0, qd)) * x;
        EXPECT_LE((joint_omega_times(qd, x) - want).norm(), kTol * (1.0 + want.norm())) << "trial " << trial;
    }
}

TEST(SpatialBlockForm, RegressorProductsSkipOnlyZeros) {
    test::RobotGenerator gen(14);
    for (int trial = 0; trial < 500; ++trial) {
        const Regressor13 y = rigid_body_regressor(gen.vec6(-5, 5), gen.vec(-3, 3), gen.vec6(-3, 3), gen.vec(-10, 10));
        const Theta13 theta = rigid_body_parameters(gen.body());
        const Vec6 e = gen.vec6(-2, 2);
        const Vec6 yt = y * theta;
        const Theta13 yte = y.transpose() * e;
        EXPECT_LE((regressor_times(y, theta) - yt).norm(), kTol * (1.0 + yt.norm())) << "trial " << trial;
        EXPECT_LE((regressor_transpose_times(y, e) - yte).norm(), kTol * (1.0 + yte.norm())) << "trial " << trial;
    }
}
