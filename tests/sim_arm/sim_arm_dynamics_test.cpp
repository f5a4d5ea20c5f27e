// The generated MuJoCo model against KDL: same chain, same parameters, same torques.
#include <gtest/gtest.h>
#include <mujoco/mujoco.h>

#include <algorithm>
#include <vector>

#include <kdl/chaindynparam.hpp>
#include <kdl/chainidsolver_recursive_newton_euler.hpp>

#include "sim_test_robots.hpp"
#include "vdcbus/drivers/mjcf_model.hpp"
#include "vdcbus/drivers/sim_arm.hpp"
#include "vdcbus/robot/robot_file.hpp"

namespace {

using vdc::drv::SimArm;
using vdc::drv::SimArmOptions;

Eigen::VectorXd random_vector(std::mt19937_64& rng, int n, double scale) {
    std::uniform_real_distribution<double> u(-scale, scale);
    Eigen::VectorXd v(n);
    for (int i = 0; i < n; ++i) v[i] = u(rng);
    return v;
}

KDL::JntArray to_jnt(const Eigen::VectorXd& v) {
    KDL::JntArray a(static_cast<unsigned>(v.size()));
    a.data = v;
    return a;
}

double sign(double v) { return v > 0.0 ? 1.0 : (v < 0.0 ? -1.0 : 0.0); }

// τ = RNE(q, q̇, q̈) + I_m q̈ + k_c sign(q̇) + k_v q̇ + c: the model the controllers assume.
Eigen::VectorXd kdl_plant_torque(const vdc::RobotDescription& r, const Eigen::VectorXd& q, const Eigen::VectorXd& qd,
                                 const Eigen::VectorXd& qdd) {
    const KDL::Chain chain = simtest::kdl_chain(r);
    KDL::ChainIdSolver_RNE rne(chain, simtest::kdl_gravity(r));
    KDL::Wrenches f_ext(chain.getNrOfSegments(), KDL::Wrench::Zero());
    KDL::JntArray tau(chain.getNrOfJoints());
    EXPECT_GE(rne.CartToJnt(to_jnt(q), to_jnt(qd), to_jnt(qdd), f_ext, tau), 0);
    Eigen::VectorXd out = tau.data;
    for (int k = 0; k < q.size(); ++k) {
        const auto& d = r.modules[static_cast<std::size_t>(k)].drive;
        out[k] += d.rotor_inertia * qdd[k] + d.coulomb * sign(qd[k]) + d.viscous * qd[k] + d.offset;
    }
    return out;
}

TEST(SimArmDynamics, ModelCarriesTheDriveParameters) {
    const auto r = simtest::random_robot(4, 7);
    SimArm arm(r, SimArmOptions{1e-3, 2});
    const mjModel* m = arm.model();
    ASSERT_EQ(m->nv, 4);
    for (int k = 0; k < 4; ++k) {
        const auto& d = r.modules[static_cast<std::size_t>(k)].drive;
        EXPECT_DOUBLE_EQ(m->dof_armature[k], d.rotor_inertia);
        EXPECT_DOUBLE_EQ(m->dof_damping[k], d.viscous);
        EXPECT_DOUBLE_EQ(m->dof_frictionloss[k], d.coulomb);
    }
    EXPECT_DOUBLE_EQ(m->opt.timestep, 1e-3 / 2);
    EXPECT_EQ(m->opt.integrator, mjINT_RK4);
}

// Inverse dynamics to round-off on random chains (rotated mounts, joint and tip frames,
// centres of mass off every axis, full inertia tensors). Both sides compute the same
// Newton-Euler sums in double precision; MuJoCo diagonalises each inertia (mju_eig3, ~1e-14
// relative), so 1e-8 relative leaves five orders of margin yet catches any wrong frame,
// sign or parameter (those give errors of order 1e-3 and up).
TEST(SimArmDynamics, InverseDynamicsEqualsKdlRne) {
    for (std::uint64_t seed = 1; seed <= 20; ++seed) {
        const int n = 1 + static_cast<int>(seed % 6);
        const auto r = simtest::random_robot(n, seed);
        SimArm arm(r, SimArmOptions{});
        std::mt19937_64 rng(seed * 31);
        for (int trial = 0; trial < 5; ++trial) {
            const Eigen::VectorXd q = random_vector(rng, n, 3.0);
            const Eigen::VectorXd qd = random_vector(rng, n, 2.0);
            const Eigen::VectorXd qdd = random_vector(rng, n, 5.0);
            const Eigen::VectorXd expected = kdl_plant_torque(r, q, qd, qdd);
            const Eigen::VectorXd got = arm.inverse_dynamics(q, qd, qdd);
            for (int k = 0; k < n; ++k)
                EXPECT_NEAR(got[k], expected[k], 1e-8 * (1.0 + std::abs(expected[k])))
                    << "seed " << seed << " trial " << trial << " joint " << k;
        }
    }
}

// Forward dynamics: (M + diag I_m) q̈ = τ - C q̇ - G - k_v q̇ - c (no Coulomb friction here:
// MuJoCo's frictionloss is a soft constraint, exact only in the limit). Same tolerance
// reasoning as above, plus one well-conditioned linear solve.
TEST(SimArmDynamics, ForwardAccelerationEqualsKdlDynParam) {
    for (std::uint64_t seed = 40; seed < 50; ++seed) {
        const int n = 2 + static_cast<int>(seed % 5);
        const auto r = simtest::random_robot(n, seed, /*with_friction=*/false);
        auto rv = r;
        for (auto& m : rv.modules) {
            m.drive.viscous = 0.3;
            m.drive.offset = 0.04;
        }
        SimArm arm(rv, SimArmOptions{});
        std::mt19937_64 rng(seed);
        const Eigen::VectorXd q = random_vector(rng, n, 3.0), qd = random_vector(rng, n, 2.0),
                              tau = random_vector(rng, n, 4.0);
        const KDL::Chain chain = simtest::kdl_chain(rv);
        KDL::ChainDynParam dyn(chain, simtest::kdl_gravity(rv));
        KDL::JntSpaceInertiaMatrix M(static_cast<unsigned>(n));
        KDL::JntArray C(static_cast<unsigned>(n)), G(static_cast<unsigned>(n));
        dyn.JntToMass(to_jnt(q), M);
        dyn.JntToCoriolis(to_jnt(q), to_jnt(qd), C);
        dyn.JntToGravity(to_jnt(q), G);
        Eigen::MatrixXd Mt = M.data;
        Eigen::VectorXd rhs = tau - C.data - G.data;
        for (int k = 0; k < n; ++k) {
            Mt(k, k) += rv.modules[static_cast<std::size_t>(k)].drive.rotor_inertia;
            rhs[k] -= 0.3 * qd[k] + 0.04;
        }
        const Eigen::VectorXd expected = Mt.ldlt().solve(rhs);
        const Eigen::VectorXd got = arm.forward_acceleration(q, qd, tau);
        for (int k = 0; k < n; ++k)
            EXPECT_NEAR(got[k], expected[k], 1e-8 * (1.0 + expected.cwiseAbs().maxCoeff())) << "seed " << seed;
    }
}

// Free fall with zero torque from a pose where gravity loads the joints: no friction, no
// damping, so kinetic (rotors included) + potential energy is conserved. RK4 at 1 ms has a
// local error of O(dt⁵); over 1 s of this swinging arm the drift measures ~1e-9 of the
// kinetic energy reached. 1e-7 of it leaves two orders of margin and still catches a wrong
// integrator (semi-implicit Euler drifts ~1e-2 here) or energy that the model loses or gains
// (armature on one side only, a missing rotor term).
TEST(SimArmDynamics, FreeFallConservesEnergy) {
    auto r = simtest::random_robot(3, 77, /*with_friction=*/false);
    SimArm arm(r, SimArmOptions{});  // the defaults: 1 kHz, RK4, one step per period
    Eigen::VectorXd q(3);
    q << 0.7, -1.1, 0.4;
    arm.set_state(q, Eigen::VectorXd::Zero(3));
    const double e0 = arm.energy().total();
    ASSERT_EQ(arm.energy().kinetic, 0.0);
    double e_min = e0, e_max = e0, kinetic_max = 0.0;
    const double zero[3] = {0.0, 0.0, 0.0};
    for (int i = 0; i < 1000; ++i) {
        arm.step_period(zero);
        const auto e = arm.energy();
        e_min = std::min(e_min, e.total());
        e_max = std::max(e_max, e.total());
        kinetic_max = std::max(kinetic_max, e.kinetic);
    }
    ASSERT_GT(kinetic_max, 1.0) << "the arm should have fallen (J)";
    EXPECT_LT(e_max - e_min, 1e-7 * kinetic_max);
    char ratio[32];
    std::snprintf(ratio, sizeof ratio, "%.3e", (e_max - e_min) / kinetic_max);
    RecordProperty("energy_drift_over_kinetic", ratio);
}

// One joint horizontal, zero torque: the initial acceleration is gravity's, as KDL says.
TEST(SimArmDynamics, FreeFallInitialAccelerationMatchesKdl) {
    vdc::RobotDescription r;
    r.name = "pendulum";
    r.gravity = vdc::Vec3(0, 0, -9.81);
    // B_1 = base turned so the joint axis (A_1's z) is horizontal (along base y).
    r.base_mount.R = Eigen::AngleAxisd(-M_PI / 2, vdc::Vec3::UnitX()).toRotationMatrix();
    vdc::ModuleDescriptor m;
    m.name = "m1";
    m.tip_frame.p = vdc::Vec3(0.3, 0, 0);
    m.distal_link.mass = 2.0;
    m.distal_link.com = vdc::Vec3(-0.1, 0, 0);  // 0.2 m from the axis along A_1's x
    m.distal_link.inertia = vdc::Vec3(0.001, 0.002, 0.002).asDiagonal();
    m.proximal_link = m.distal_link;
    m.drive.rotor_inertia = 0.05;
    r.modules.push_back(m);
    SimArm arm(r, SimArmOptions{});
    const Eigen::VectorXd q = Eigen::VectorXd::Zero(1), qd = Eigen::VectorXd::Zero(1);
    const Eigen::VectorXd qdd = arm.forward_acceleration(q, qd, Eigen::VectorXd::Zero(1));
    // Closed form: the com is 0.2 m out along a horizontal x, so |τ_g| = m g 0.2 and the
    // inertia about the axis is I_zz + m·0.2² + I_m.
    const double expected = 2.0 * 9.81 * 0.2 / (0.002 + 2.0 * 0.04 + 0.05);
    EXPECT_NEAR(std::abs(qdd[0]), expected, 1e-9 * expected);
    // and its sign: KDL's forward dynamics from the same chain.
    const KDL::Chain chain = simtest::kdl_chain(r);
    KDL::ChainDynParam dyn(chain, simtest::kdl_gravity(r));
    KDL::JntArray G(1);
    dyn.JntToGravity(to_jnt(q), G);
    EXPECT_NEAR(qdd[0], -G(0) / (0.002 + 2.0 * 0.04 + 0.05), 1e-9 * expected);
}

// The generator merges each distal link with the next module's proximal link (one body per
// module); KDL keeps them as separate segments. Same mass matrix (rotors included) on random
// chains of 3-6 modules, to round-off: any error in the merged com or tensor, or in the frame
// the proximal link is moved into, shows here at 1e-3 and up.
TEST(SimArmDynamics, MergedLinksGiveKdlsMassMatrix) {
    for (std::uint64_t seed = 60; seed < 68; ++seed) {
        const int n = 3 + static_cast<int>(seed % 4);
        const auto r = simtest::random_robot(n, seed);
        SimArm arm(r, SimArmOptions{});
        const mjModel* m = arm.model();
        ASSERT_EQ(m->nbody, n + 2) << "world, m1_proximal and one body per module";
        ASSERT_EQ(m->nv, n);
        std::mt19937_64 rng(seed);
        const Eigen::VectorXd q = random_vector(rng, n, 3.0);
        mjData* d = mj_makeData(m);
        for (int k = 0; k < n; ++k) d->qpos[k] = q[k];
        mj_forward(m, d);
        std::vector<mjtNum> full(static_cast<std::size_t>(n * n));
        mj_fullM(m, full.data(), d->qM);
        mj_deleteData(d);
        const KDL::Chain chain = simtest::kdl_chain(r);
        KDL::ChainDynParam dyn(chain, simtest::kdl_gravity(r));
        KDL::JntSpaceInertiaMatrix M(static_cast<unsigned>(n));
        dyn.JntToMass(to_jnt(q), M);
        const double scale = 1.0 + M.data.cwiseAbs().maxCoeff();
        for (int i = 0; i < n; ++i)
            for (int j = 0; j < n; ++j) {
                const double expected =
                    M.data(i, j) + (i == j ? r.modules[static_cast<std::size_t>(i)].drive.rotor_inertia : 0.0);
                EXPECT_NEAR(full[static_cast<std::size_t>(i * n + j)], expected, 1e-8 * scale)
                    << "seed " << seed << " M(" << i << "," << j << ")";
            }
    }
}

TEST(SimArmDynamics, RigidUnionOfTwoPointMasses) {
    vdc::RigidBody a, b;
    a.mass = 1.0;
    a.com = vdc::Vec3(1.0, 0.0, 0.0);
    a.inertia = vdc::Vec3(0.1, 0.2, 0.3).asDiagonal();
    b.mass = 3.0;
    b.com = vdc::Vec3(-1.0, 2.0, 0.0);
    b.inertia = vdc::Vec3(0.01, 0.02, 0.03).asDiagonal();
    const vdc::RigidBody u = vdc::drv::rigid_union(a, b);
    EXPECT_DOUBLE_EQ(u.mass, 4.0);
    EXPECT_NEAR((u.com - vdc::Vec3(-0.5, 1.5, 0.0)).norm(), 0.0, 1e-15);
    // d_a = (1.5, -1.5, 0), d_b = (-0.5, 0.5, 0): Σ m d dᵀ = [[3, -3, 0], [-3, 3, 0], [0, 0, 0]].
    vdc::Mat3 expected;
    expected << 0.11 + 3.0, 3.0, 0.0,  //
        3.0, 0.22 + 3.0, 0.0,          //
        0.0, 0.0, 0.33 + 6.0;
    EXPECT_NEAR((u.inertia - expected).cwiseAbs().maxCoeff(), 0.0, 1e-14) << u.inertia;
}

// `vdc-hil --modules 64`: the demo module 64 times. With two bodies per module the MJCF nested
// ~130 elements deep and MuJoCo's XML parser (tinyxml2, limit 100) refused it. One body per
// module: it compiles, matches KDL, and steps.
TEST(SimArmDynamics, SixtyFourModulesCompileMatchKdlAndStep) {
    constexpr int n = 64;
    const auto r = vdc::replicate_module(vdc::load_robot_file(std::string(VDCBUS_SOURCE_DIR) + "/robots/demo6.yaml"), n);
    const std::string xml = vdc::drv::robot_to_mjcf(r, {});
    int depth = 0, max_depth = 0;
    for (std::size_t i = xml.find('<'); i != std::string::npos; i = xml.find('<', i + 1)) {
        const std::size_t close = xml.find('>', i);
        ASSERT_NE(close, std::string::npos);
        if (xml[i + 1] == '/') {
            --depth;
        } else if (xml[close - 1] != '/') {
            max_depth = std::max(max_depth, ++depth);
        } else {
            max_depth = std::max(max_depth, depth + 1);
        }
    }
    EXPECT_EQ(depth, 0);
    EXPECT_LE(max_depth, n + 4);

    SimArm arm(r, SimArmOptions{});
    ASSERT_EQ(arm.joints(), n);
    ASSERT_EQ(arm.model()->nbody, n + 2);
    std::mt19937_64 rng(64);
    const Eigen::VectorXd q = random_vector(rng, n, 1.0), qd = random_vector(rng, n, 0.5),
                          qdd = random_vector(rng, n, 1.0);
    const Eigen::VectorXd expected = kdl_plant_torque(r, q, qd, qdd);
    const Eigen::VectorXd got = arm.inverse_dynamics(q, qd, qdd);
    const double scale = 1.0 + expected.cwiseAbs().maxCoeff();
    for (int k = 0; k < n; ++k) EXPECT_NEAR(got[k], expected[k], 1e-8 * scale) << "joint " << k;

    arm.set_state(q, Eigen::VectorXd::Zero(n));
    const std::vector<double> zero(n, 0.0);
    for (int i = 0; i < 100; ++i) arm.step_period(zero.data());
    EXPECT_NEAR(arm.time(), 0.1, 1e-12);
    EXPECT_TRUE(arm.positions().allFinite());
    EXPECT_TRUE(arm.velocities().allFinite());
    EXPECT_GT((arm.positions() - q).cwiseAbs().maxCoeff(), 1e-6) << "gravity moves the arm";
}

TEST(SimArmDynamics, InvalidInertiaIsReportedWithTheRobotName) {
    auto r = simtest::random_robot(2, 3);
    r.modules[1].distal_link.inertia = vdc::Vec3(0.001, 0.001, 0.01).asDiagonal();  // 0.01 > 0.001 + 0.001
    try {
        SimArm arm(r, SimArmOptions{});
        FAIL() << "MuJoCo accepted an inertia that violates the triangle inequality";
    } catch (const std::runtime_error& e) {
        EXPECT_NE(std::string(e.what()).find(r.name), std::string::npos) << e.what();
    }
}

// An engaged brake holds the joint against gravity and commanded torque.
TEST(SimArmDynamics, BrakeHoldsTheJoint) {
    auto r = simtest::random_robot(3, 11, false);
    SimArm arm(r, SimArmOptions{});
    Eigen::VectorXd q(3);
    q << 0.5, 1.0, -0.5;
    arm.set_state(q, Eigen::VectorXd::Zero(3));
    arm.set_brake(1, true);
    const double tau[3] = {0.0, 5.0, 0.0};
    for (int i = 0; i < 1000; ++i) arm.step_period(tau);
    EXPECT_EQ(arm.position(1), 1.0);  // reset to the caught position after every substep
    EXPECT_EQ(arm.velocity(1), 0.0);
    EXPECT_GT(std::abs(arm.position(0) - 0.5) + std::abs(arm.position(2) + 0.5), 1e-3) << "others move";
    arm.set_brake(1, false);
    for (int i = 0; i < 200; ++i) arm.step_period(tau);
    EXPECT_GT(std::abs(arm.position(1) - 1.0), 1e-3) << "released, the joint moves";
}

}  // namespace
