// The time warp with which the trajectory restarts after a hold (docs/master.md, "Recovery").
//
// After a hold the arm stands still at the pose the brakes caught. The trajectory restarts
// there (Trajectory::start with the measured q), but its own start need not be at rest: the
// standard one, q0 + A(1 − cos ωt), starts with q̈ = Aω². Evaluated at a warped time s(t)
// instead of t, with ṡ = 3x² − 2x³ (x = t/T) for t < T and ṡ = 1 after, every joint starts
// with q̇_d = q̈_d = 0 (chain rule: q̇_d = q'(s)ṡ, q̈_d = q''(s)ṡ² + q'(s)s̈, and ṡ(0) = s̈(0) = 0),
// so the first torque after the resume is the one that holds the pose (the brake's load):
// no step. ṡ and s̈ are continuous at T (ṡ = 1, s̈ = 0), so the blend adds no jump either.
#pragma once
#include <span>

#include "vdcbus/core/master_law.hpp"

namespace vdc::master {

struct TimeWarp {
    double s = 0.0, ds = 1.0, dds = 0.0;  // s(t), ṡ, s̈
};

constexpr TimeWarp resume_warp(double t, double ramp_s) noexcept {
    if (!(ramp_s > 0.0) || t >= ramp_s) return {t - 0.5 * (ramp_s > 0.0 ? ramp_s : 0.0), 1.0, 0.0};
    if (t <= 0.0) return {0.0, 0.0, 0.0};
    const double x = t / ramp_s;
    return {ramp_s * (x * x * x - 0.5 * x * x * x * x), x * x * (3.0 - 2.0 * x), 6.0 * x * (1.0 - x) / ramp_s};
}

// Setpoints evaluated at s(t) turned into setpoints in t.
inline void apply_warp(const TimeWarp& w, std::span<JointSetpoint> sp) noexcept {
    for (auto& p : sp) {
        p.acceleration = p.acceleration * w.ds * w.ds + p.velocity * w.dds;
        p.velocity *= w.ds;
    }
}

}  // namespace vdc::master
