#include "vdcbus/core/in_process_arm.hpp"

namespace vdc {

InProcessArm make_in_process_arm(std::span<const ModuleDescriptor> modules, const Vec3& gravity,
                                 const Pose& base_mount, const ControlGains& gains, double dt) {
    InProcessArm arm;
    std::vector<ModuleKinematics> kin;
    for (const auto& m : modules) {
        kin.push_back(kinematics_of(m));
        arm.module_models.push_back(make_module_model(m, gains));
        arm.module_data.push_back(make_module_data(arm.module_models.back(), dt));
    }
    arm.chain = make_chain_model(kin, gravity, base_mount, gains.lambda);
    arm.chain_data = make_chain_data(arm.chain);
    const std::size_t n = modules.size();
    arm.a.resize(n);
    arm.b.resize(n);
    arm.c.resize(n);
    arm.d.resize(n);
    arm.q.resize(n);
    arm.qd.resize(n);
    return arm;
}

void run_cycle(InProcessArm& arm, std::span<const double> q, std::span<const double> qd,
               std::span<const JointSetpoint> desired, bool analytic, double dt, std::span<double> tau) {
    const std::size_t n = arm.chain.n;
    for (std::size_t k = 0; k < n; ++k) {  // Step 1: Communication A
        arm.a[k] = CommA{q[k], true, qd[k]};
        arm.q[k] = arm.a[k].joint_position;
        arm.qd[k] = arm.a[k].joint_velocity;
    }
    required_velocities(arm.chain, arm.chain_data, arm.q, arm.qd, desired, analytic, arm.b);  // Steps 2, 3
    for (std::size_t k = 0; k < n; ++k)  // Steps 4, 5
        arm.c[k] = required_net_force(arm.module_models[k], arm.module_data[k], q[k], qd[k], arm.b[k], dt);
    projection_torques(arm.chain, arm.chain_data, arm.c, arm.d);  // Steps 6, 7
    for (std::size_t k = 0; k < n; ++k)  // Step 8
        tau[k] = joint_control_torque(arm.module_models[k], arm.module_data[k], arm.d[k], dt);
}

}  // namespace vdc
