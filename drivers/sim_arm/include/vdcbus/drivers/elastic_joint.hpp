// The harmonic drive's flexibility: the motor (rotor inertia J_m, joint-referred) and the link
// joined by a torsional spring-damper, τ_s = k (θ − q) + d (θ̇ − q̇) acting on the link and
// −τ_s on the motor. SimArm integrates the link side in MuJoCo (the spring as the joint's own
// stiffness about a reference angle, so every RK4 stage sees it) and the motor side here, one
// substep h at a time, as a drift-kick-drift (position Verlet) step: the link's spring
// reference is the motor's midpoint θ + ω h/2, and the motor's kick uses the link's midpoint
// (the mean of its states before and after MuJoCo's step). Both sides then feel the same
// spring impulse (to O(h³)), so momentum is kept; with the link seeing the motor's start and
// the motor the link's end instead, the half-substep delay between them acts as negative
// damping of the rigid motion and the arm runs away.
#pragma once
#include <cmath>

namespace vdc::drv {

struct MotorSide {
    double angle = 0.0;     // θ, joint-referred (motor angle / gear ratio), rad
    double velocity = 0.0;  // θ̇, rad/s
};

// Where the link's spring is anchored during the substep: the motor's predicted midpoint.
inline double motor_midpoint(const MotorSide& m, double h) noexcept { return m.angle + 0.5 * h * m.velocity; }

// The damper's torque on the link over a substep, d (θ̇ − q̇) from the states at its start;
// the motor gets the opposite, so the pair exchanges momentum and never creates it.
// (Explicit: stable while h d (1/J_m + 1/J_l) < 2, far from the documented values: 0.04 at
// d = 2, h = 0.1 ms, J_l = 5e-3 kg·m².)
inline double damper_torque(const MotorSide& m, double qd, double damping) noexcept {
    return damping * (m.velocity - qd);
}

// One substep h of J_m θ̈ = τ_m − k (θ − q) − damper, with q_mid the link's midpoint angle:
// drift to the midpoint, kick, drift. Second order and symplectic (without the damper);
// stable for h·sqrt(k/J_m) < 2.
inline void step_motor(MotorSide& m, double motor_torque, double q_mid, double damper, double stiffness,
                       double inertia, double h) noexcept {
    const double mid = motor_midpoint(m, h);
    m.velocity += h * (motor_torque - stiffness * (mid - q_mid) - damper) / inertia;
    m.angle = mid + 0.5 * h * m.velocity;
}

// The two-mass resonance with the link inertia J_l: ω = sqrt(k (1/J_m + 1/J_l)) = sqrt(k / J_eff),
// J_eff = J_m J_l / (J_m + J_l), rad/s.
inline double elastic_resonance(double stiffness, double motor_inertia, double link_inertia) noexcept {
    return std::sqrt(stiffness * (1.0 / motor_inertia + 1.0 / link_inertia));
}

}  // namespace vdc::drv
