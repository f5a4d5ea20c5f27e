// The test that matters (docs/vdc-math.md, "How it is checked"): with exact parameters, q_d = q,
// q̇_d = q̇, q̈_d = q̈ and analytic accelerations, the distributed law's torques equal KDL's
// recursive Newton-Euler plus the drive terms.
#include <gtest/gtest.h>

#include <cmath>

#include "kdl_reference.hpp"
#include "random_robot.hpp"
#include "vdcbus/core/in_process_arm.hpp"

using namespace vdc;

namespace {

std::vector<double> distributed_torques(const test::RandomChain& c, const std::vector<double>& q,
                                        const std::vector<double>& qd, const std::vector<double>& qdd) {
    ControlGains gains;  // feedback gains are irrelevant when V_r = V; keep them non-zero
    InProcessArm arm = make_in_process_arm(c.modules, c.gravity, c.base_mount, gains, 1e-3);
    std::vector<JointSetpoint> desired(q.size());
    for (std::size_t k = 0; k < q.size(); ++k) desired[k] = {q[k], qd[k], qdd[k]};
    std::vector<double> tau(q.size());
    run_cycle(arm, q, qd, desired, /*analytic=*/true, 1e-3, tau);
    return tau;
}

// 1e-9·(1 + |τ|): sixteen modules of O(1) transforms accumulate round-off of order
// n·1e-15 relative; 1e-9 leaves six orders of magnitude of margin and still catches any
// missing term (the smallest physical term, a 1 cm offset on a 0.2 kg link at 1 rad/s², is 2e-3).
void expect_matches_kdl(const test::RandomChain& c, const std::vector<double>& q, const std::vector<double>& qd,
                        const std::vector<double>& qdd, const std::string& what) {
    const auto got = distributed_torques(c, q, qd, qdd);
    const auto want = test::reference_torques(c.modules, c.base_mount, c.gravity, q, qd, qdd);
    ASSERT_EQ(got.size(), want.size());
    for (std::size_t k = 0; k < got.size(); ++k)
        EXPECT_LE(std::abs(got[k] - want[k]), 1e-9 * (1.0 + std::abs(want[k])))
            << what << " joint " << k + 1 << ": vdc " << got[k] << " kdl " << want[k];
}

}  // namespace

TEST(Exactness, RandomChainsOneToSixteenModules) {
    test::RobotGenerator gen(42);
    for (std::size_t n = 1; n <= 16; ++n) {
        for (int trial = 0; trial < 5; ++trial) {
            const auto chain = gen.chain(n);
            std::vector<double> q(n), qd(n), qdd(n);
            for (std::size_t k = 0; k < n; ++k) {
                q[k] = gen.uniform(-3, 3);
                qd[k] = gen.uniform(-2, 2);
                qdd[k] = gen.uniform(-5, 5);
            }
            expect_matches_kdl(chain, q, qd, qdd, "n=" + std::to_string(n) + " trial " + std::to_string(trial));
        }
    }
}

TEST(Exactness, StaticAndZeroVelocityStates) {
    // sign(0) = 0 in both; gravity alone must also match.
    test::RobotGenerator gen(7);
    const auto chain = gen.chain(6);
    const std::vector<double> zero(6, 0.0);
    std::vector<double> q(6);
    for (auto& x : q) x = gen.uniform(-3, 3);
    expect_matches_kdl(chain, q, zero, zero, "static");
}

// Correction 2: the proximal link of module 1 is bolted to the base. A heavy, off-axis
// proximal link must not appear in joint 1's torque (seed eq. 18 printed literally would
// put its gravity moment there).
TEST(Exactness, HeavyOffAxisProximalLinkDoesNotLeakIntoJointOne) {
    test::RobotGenerator gen(9);
    test::RandomChain c = gen.chain(1);
    c.modules[0].proximal_link.mass = 50.0;
    c.modules[0].proximal_link.com = Vec3(0.3, -0.2, 0.25);
    c.gravity = Vec3(0.3, -9.0, -3.0);
    const std::vector<double> q{0.7}, qd{0.5}, qdd{-1.2};
    expect_matches_kdl(c, q, qd, qdd, "n=1 heavy proximal");

    // And the torque is independent of the proximal link altogether.
    const auto with_heavy = distributed_torques(c, q, qd, qdd);
    c.modules[0].proximal_link.mass = 0.5;
    const auto with_light = distributed_torques(c, q, qd, qdd);
    EXPECT_NEAR(with_heavy[0], with_light[0], 1e-12 * (1.0 + std::abs(with_light[0])));
}

// Correction 1: gravity reaches every link through Communication B; a pure rotation of the
// gravity direction must change the torques exactly as KDL says.
TEST(Exactness, GravityInEveryDirection) {
    test::RobotGenerator gen(11);
    const auto base = gen.chain(4);
    const std::vector<double> q{0.3, -1.1, 2.0, 0.4}, qd{0, 0, 0, 0}, qdd{0, 0, 0, 0};
    for (const Vec3& g : {Vec3(9.81, 0, 0), Vec3(0, 9.81, 0), Vec3(0, 0, 9.81), Vec3(-5, 5, -7)}) {
        auto c = base;
        c.gravity = g;
        expect_matches_kdl(c, q, qd, qdd, "gravity");
    }
}
