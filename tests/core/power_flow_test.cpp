// Virtual power flow (seed Definition 1, eqs. 33-34): at each cut T_k = B_{k+1} the two
// neighbours see the same velocities and forces, so p_{T_k} = p_{B_{k+1}}. Here T_k's
// velocities come from module k's Step 4 and B_{k+1}'s from the master's Step 2: two code
// paths that must agree.
#include <gtest/gtest.h>

#include "random_robot.hpp"
#include "vdcbus/core/in_process_arm.hpp"
#include "vdcbus/core/spatial.hpp"

using namespace vdc;

TEST(VirtualPowerFlow, EqualOnBothSidesOfEveryCut) {
    test::RobotGenerator gen(21);
    for (int trial = 0; trial < 20; ++trial) {
        const std::size_t n = 2 + trial % 7;
        const auto c = gen.chain(n);
        ControlGains gains;
        InProcessArm arm = make_in_process_arm(c.modules, c.gravity, c.base_mount, gains, 1e-3);
        std::vector<double> q(n), qd(n), tau(n);
        std::vector<JointSetpoint> desired(n);
        for (std::size_t k = 0; k < n; ++k) {
            q[k] = gen.uniform(-3, 3);
            qd[k] = gen.uniform(-2, 2);
            desired[k] = {gen.uniform(-3, 3), gen.uniform(-2, 2), gen.uniform(-5, 5)};  // V_r ≠ V
        }
        run_cycle(arm, q, qd, desired, true, 1e-3, tau);
        for (std::size_t k = 0; k + 1 < n; ++k) {
            const Mat6 u_tb = force_transform(Pose{c.modules[k + 1].mount_R, Vec3::Zero()});  // ᵀᵏU_Bᵏ⁺¹
            const Vec6 f_b = gen.vec6(-20, 20);                        // actual force at B_{k+1}
            const Vec6& f_r_b = arm.chain_data.force_at_base[k + 1];   // ᴮᵏ⁺¹F_r
            const Vec6 e_b = arm.b[k + 1].required_velocity - arm.b[k + 1].velocity;
            const Vec6 e_t = arm.module_data[k].tip_required_velocity - arm.module_data[k].tip_velocity;
            const double p_b = e_b.dot(f_r_b - f_b);
            const double p_t = e_t.dot(u_tb * f_r_b - u_tb * f_b);
            EXPECT_NEAR(p_t, p_b, 1e-10 * (1.0 + std::abs(p_b))) << "trial " << trial << " cut " << k + 1;
            // The velocities themselves agree too (the stronger statement).
            EXPECT_LE((u_tb.transpose() * arm.module_data[k].tip_velocity - arm.b[k + 1].velocity).norm(), 1e-12);
        }
    }
}
