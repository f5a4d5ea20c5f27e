#include <algorithm>
#include <cmath>

#include "joint_model.hpp"

namespace vdc::drive_sim {

void OwnJoint::actuate(bool power, bool brake, double torque) noexcept {
    brake_ = brake;
    tau_ = power && !brake ? torque : 0.0;
}

void OwnJoint::advance(double dt_s) noexcept {
    if (brake_) {
        qd_ = 0.0;
        return;
    }
    constexpr double kSubstep = 1e-3;
    while (dt_s > 0) {
        const double h = std::min(kSubstep, dt_s);
        dt_s -= h;
        const double drive = tau_ - p_.viscous * qd_;
        if (qd_ == 0.0 && std::abs(drive) <= p_.coulomb) continue;  // stiction holds
        const double friction = qd_ != 0.0 ? std::copysign(p_.coulomb, qd_) : std::copysign(p_.coulomb, drive);
        double next = qd_ + h * (drive - friction) / p_.inertia;
        if (qd_ != 0.0 && (next > 0) != (qd_ > 0) && std::abs(tau_) <= p_.coulomb) next = 0.0;  // friction stops it
        qd_ = next;
        q_ += h * qd_;
    }
}

}  // namespace vdc::drive_sim
