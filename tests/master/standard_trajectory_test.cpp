// The standard trajectory stays within the bundled arms' limits: the torque it needs
// (inverse dynamics of the nominal model + drive terms, on the trajectory itself) and its
// velocity, sampled every 5 ms over 20 s from q0 = 0.
#include <gtest/gtest.h>

#include <cmath>

#include "vdcbus/master/baseline_laws.hpp"
#include "vdcbus/master/trajectory.hpp"
#include "vdcbus/robot/robot_file.hpp"

using namespace vdc;
using namespace vdc::master;

namespace {
void check(const std::string& file, double amplitude = TrajectoryOptions{}.standard_amplitude) {
    const RobotDescription r = load_robot_file(std::string(VDCBUS_SOURCE_DIR) + "/robots/" + file);
    const std::size_t n = r.modules.size();
    TrajectoryOptions to;
    to.standard_amplitude = amplitude;
    Trajectory tr(to, n);
    tr.start(std::vector<double>(n, 0.0));
    CtcLaw law(CtcGains{}, r.modules, r.base_mount, r.gravity);
    std::vector<JointSetpoint> s(n);
    std::vector<double> q(n), qd(n), tau(n);
    double max_ratio = 0.0, max_v = 0.0;
    for (double t = 0.0; t <= 20.0; t += 0.005) {
        tr.evaluate(t, s);
        for (std::size_t k = 0; k < n; ++k) {
            q[k] = s[k].position;
            qd[k] = s[k].velocity;
            max_v = std::max(max_v, std::abs(qd[k]) / r.modules[k].limits.velocity);
        }
        law.compute(q, qd, s, tau);  // zero error: τ is exactly the trajectory's inverse dynamics
        for (std::size_t k = 0; k < n; ++k) max_ratio = std::max(max_ratio, std::abs(tau[k]) / r.modules[k].limits.torque);
    }
    std::fprintf(stderr, "A=%.3f %s: standard trajectory needs at most %.0f %% of a torque limit, %.0f %% of a velocity limit\n",
                 amplitude, file.c_str(), 100 * max_ratio, 100 * max_v);
    // "Well within": leave a third of the torque for feedback and model error.
    EXPECT_LT(max_ratio, 0.67) << file;
    EXPECT_LT(max_v, 0.67) << file;
}
}  // namespace

TEST(StandardTrajectory, Demo6WithinLimits) { check("demo6.yaml"); }
TEST(StandardTrajectory, Demo12WithinLimits) { check("demo12.yaml"); }

// The baselines never ask a joint for more than its limits.torque, however large the error:
// a far setpoint saturates each joint's torque at exactly its limit.
TEST(BaselineLaws, TheTorqueSentIsClampedToEachJointsLimit) {
    const RobotDescription r = load_robot_file(std::string(VDCBUS_SOURCE_DIR) + "/robots/demo6.yaml");
    const std::size_t n = r.modules.size();
    std::vector<double> q(n, 0.0), qd(n, 0.0), tau(n, 0.0);
    std::vector<JointSetpoint> far(n, JointSetpoint{100.0, 50.0, 1000.0});
    CtcLaw ctc(CtcGains{}, r.modules, r.base_mount, r.gravity);
    ctc.compute(q, qd, far, tau);
    // (M(q) a couples the joints, so a joint's sign need not be its own error's: the size is the limit.)
    for (std::size_t k = 0; k < n; ++k) EXPECT_EQ(std::abs(tau[k]), r.modules[k].limits.torque) << "ctc joint " << k + 1;
    PidLaw pid(PidGains{}, r.modules);
    for (auto& s : far) s = JointSetpoint{-100.0, -50.0, 0.0};
    for (int c = 0; c < 10; ++c) pid.compute(q, qd, far, 1e-3, tau);
    for (std::size_t k = 0; k < n; ++k) EXPECT_EQ(tau[k], -r.modules[k].limits.torque) << "pid joint " << k + 1;
    // Within the limit nothing changes: a small error gives the unclamped law.
    PidLaw small(PidGains{}, r.modules);
    std::vector<JointSetpoint> near(n, JointSetpoint{1e-3, 0.0, 0.0});
    small.compute(q, qd, near, 1e-3, tau);
    const PidGains g{};
    EXPECT_DOUBLE_EQ(tau[0], g.kp * 1e-3 + g.ki * 1e-3 * 1e-3);
}
