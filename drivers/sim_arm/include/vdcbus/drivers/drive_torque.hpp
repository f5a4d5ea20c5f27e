// The drive's torque path, command → torque at the joint (pure functions over explicit state):
// the current loop's first-order lag, the torque ripple, and the saturation at the drive limit.
#pragma once
#include <cmath>
#include <numbers>

namespace vdc::drv {

// First-order lag τ_d' = (u − τ_d) / T_lag with the command u held over an interval h (a
// sampled command): solved exactly, so any substep length gives the same trajectory.
struct CurrentLoopLag {
    double time_constant_s = 0.0;  // 0: no lag (the torque follows at once)
    double torque = 0.0;           // delivered now, N·m

    // Advances by h under command u; returns the mean delivered torque over the interval
    // (what the joint's momentum gets: the impulse / h).
    double advance(double u, double h) noexcept {
        if (!(time_constant_s > 0.0)) {
            torque = u;
            return u;
        }
        const double x = h / time_constant_s;
        const double decay = std::exp(-x);
        const double gap = torque - u;
        // (1 − e^{−x}) / x, from expm1 so that it stays accurate for h ≪ T_lag.
        const double mean_factor = -std::expm1(-x) / x;
        torque = u + gap * decay;
        return u + gap * mean_factor;
    }
};

// Ripple: the torque the drive delivers at motor angle θ_m = gear_ratio · joint angle,
// τ (1 + a sin(cycles · θ_m)). (A commutation and cogging ripple, proportional to the torque.)
inline double ripple_torque(double torque, double joint_angle, double amplitude, int cycles,
                            double gear_ratio) noexcept {
    if (!(amplitude > 0.0) || cycles <= 0) return torque;
    return torque * (1.0 + amplitude * std::sin(static_cast<double>(cycles) * gear_ratio * joint_angle));
}

// The drive cannot deliver more than its limit (limit ≤ 0: none given).
inline double saturate(double torque, double limit) noexcept {
    return limit > 0.0 && std::abs(torque) > limit ? std::copysign(limit, torque) : torque;
}

}  // namespace vdc::drv
