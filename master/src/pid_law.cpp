#include <algorithm>

#include "vdcbus/master/baseline_laws.hpp"

namespace vdc::master {

PidLaw::PidLaw(const PidGains& g, std::span<const ModuleDescriptor> modules) : g_(g), n_(modules.size()) {
    for (std::size_t k = 0; k < n_; ++k) torque_limit_[k] = modules[k].limits.torque;
}

void PidLaw::compute(std::span<const double> q, std::span<const double> qd, std::span<const JointSetpoint> desired,
                     double dt, std::span<double> tau) noexcept {
    for (std::size_t k = 0; k < n_; ++k) {
        const double e = desired[k].position - q[k];
        const double de = desired[k].velocity - qd[k];
        // Anti-windup: the integral term alone never asks for more than the joint's torque limit.
        if (g_.ki > 0.0) {
            const double cap = torque_limit_[k] / g_.ki;
            integral_[k] = std::clamp(integral_[k] + e * dt, -cap, cap);
        }
        // The module clamps what reaches its joint anyway; the law does not ask beyond it either.
        tau[k] = std::clamp(g_.kp * e + g_.ki * integral_[k] + g_.kd * de, -torque_limit_[k], torque_limit_[k]);
    }
}

}  // namespace vdc::master
