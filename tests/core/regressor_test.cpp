#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>

#include "random_robot.hpp"
#include "vdcbus/core/rigid_body.hpp"
#include "vdcbus/core/spatial.hpp"

using namespace vdc;

// Y_A θ_A must equal M_A d/dt V_r + C_A(ω) V_r + G_A (seed eq. 4). Both sides are a handful
// of products of O(1)..O(10) numbers, so agreement to 1e-12 relative is round-off.
TEST(Regressor, EqualsDirectRigidBodyDynamics) {
    test::RobotGenerator gen(1);
    for (int trial = 0; trial < 500; ++trial) {
        const RigidBody body = gen.body();
        const Vec6 dvr = gen.vec6(-5, 5), vr = gen.vec6(-3, 3);
        const Vec3 omega = gen.vec(-3, 3), g_up = gen.vec(-10, 10);
        const Vec6 direct = mass_matrix(body) * dvr + coriolis_matrix(body, omega) * vr + gravity_force(body, g_up);
        const Vec6 via_regressor = rigid_body_regressor(dvr, omega, vr, g_up) * rigid_body_parameters(body);
        EXPECT_LE((direct - via_regressor).norm(), 1e-12 * (1.0 + direct.norm())) << "trial " << trial;
    }
}

TEST(Regressor, ColumnsAreTheResponseToUnitParameters) {
    // Linearity: Y(:,γ) is the response with θ = e_γ, so Y(θ1 + θ2) = Yθ1 + Yθ2 and Y(0) = 0
    // holds by construction; check that every column is actually exercised (no zero column).
    test::RobotGenerator gen(2);
    const Regressor13 Y = rigid_body_regressor(gen.vec6(-1, 1), gen.vec(-1, 1), gen.vec6(-1, 1), gen.vec(-1, 1));
    for (int c = 0; c < 13; ++c) EXPECT_GT(Y.col(c).norm(), 1e-6) << "column " << c;
}

TEST(Regressor, CoriolisIsSkewSymmetricAndMassSymmetricPositive) {
    test::RobotGenerator gen(3);
    for (int trial = 0; trial < 200; ++trial) {
        const RigidBody body = gen.body();
        const Mat6 C = coriolis_matrix(body, gen.vec(-5, 5));
        EXPECT_LE((C + C.transpose()).norm(), 1e-12 * (1.0 + C.norm()));
        const Mat6 M = mass_matrix(body);
        EXPECT_LE((M - M.transpose()).norm(), 1e-14);
        EXPECT_GT(Eigen::SelfAdjointEigenSolver<Mat6>(M).eigenvalues().minCoeff(), 0.0);
    }
}

// With V_r = V the body-frame equation is Newton-Euler: check against the textbook form at
// the centre of mass, f = m(a_c − g), n_c = I_c ω̇ + ω × I_c ω, moved to the frame origin.
TEST(Regressor, ReproducesNewtonEulerAtTheCentreOfMass) {
    test::RobotGenerator gen(4);
    for (int trial = 0; trial < 200; ++trial) {
        const RigidBody b = gen.body();
        const Vec6 V = gen.vec6(-2, 2), dV = gen.vec6(-4, 4);
        const Vec3 g_up = gen.vec(-10, 10);
        const Vec3 v = V.head<3>(), w = V.tail<3>(), dv = dV.head<3>(), dw = dV.tail<3>();
        // Body-frame derivative of the com velocity v_c = v + ω×r, plus ω × v_c for the
        // rotating frame: the inertial acceleration of the com in body components.
        const Vec3 vc = v + w.cross(b.com);
        const Vec3 ac = dv + dw.cross(b.com) + w.cross(vc);
        const Vec3 f = b.mass * (ac + g_up);
        const Vec3 nc = b.inertia * dw + w.cross(b.inertia * w);
        const Vec3 n = nc + b.com.cross(f);
        Vec6 expected;
        expected << f, n;
        const Vec6 got = rigid_body_regressor(dV, w, V, g_up) * rigid_body_parameters(b);
        EXPECT_LE((got - expected).norm(), 1e-12 * (1.0 + expected.norm())) << "trial " << trial;
    }
}
