// The stream's desired motion (stream_follower.hpp; the formulas: docs/streaming.md).
#include "vdcbus/master/stream_follower.hpp"

#include <algorithm>
#include <cmath>

namespace vdc::master {

void StreamFollower::start(std::span<const double> q0) noexcept {
    for (std::size_t k = 0; k < n_; ++k) anchor_[k] = {k < q0.size() ? q0[k] : 0.0, 0.0, 0.0};
    t_anchor_ = 0.0;
    streaming_ = false;
    client_ = 0;
    last_stamp_ = 0.0;
    offset_ = 0.0;
    t_taken_ = 0.0;
}

JointSetpoint StreamFollower::extrapolate(const JointSetpoint& a, double dt) noexcept {
    dt = std::max(dt, 0.0);
    const double h = std::min(dt, kAccelerationHorizon);
    const double q = a.position + a.velocity * h + 0.5 * a.acceleration * h * h;
    const double v = a.velocity + a.acceleration * h;
    if (dt <= kAccelerationHorizon) return {q, v, a.acceleration};
    return {q + v * (dt - kAccelerationHorizon), v, 0.0};
}

double StreamFollower::stop_duration() const noexcept {
    // One T for every joint, so that the arm comes to rest as a whole along its path.
    double v = 0.0;
    for (std::size_t k = 0; k < n_; ++k) v = std::max(v, std::abs(extrapolate(k, o_.timeout_s).velocity));
    return std::max(kMinStop, 1.5 * v / o_.max_acceleration);
}

double StreamFollower::stop_end() const noexcept { return t_anchor_ + o_.timeout_s + stop_duration(); }

StreamMode StreamFollower::mode(double t) const noexcept {
    if (!streaming_) return StreamMode::waiting;
    return t - t_anchor_ > o_.timeout_s ? StreamMode::holding : StreamMode::streaming;
}

void StreamFollower::evaluate(double t, std::span<JointSetpoint> out) const noexcept {
    const std::size_t n = std::min(n_, out.size());
    const double dt = std::max(0.0, t - t_anchor_);
    if (!streaming_ || dt <= o_.timeout_s) {
        for (std::size_t k = 0; k < n; ++k) out[k] = streaming_ ? extrapolate(k, dt) : anchor_[k];
        return;
    }
    const double T = stop_duration();
    const double u = std::min(1.0, (dt - o_.timeout_s) / T);
    const double u2 = u * u, u3 = u2 * u;
    for (std::size_t k = 0; k < n; ++k) {
        const JointSetpoint s1 = extrapolate(k, o_.timeout_s);
        const double v1 = s1.velocity;
        out[k] = {s1.position + v1 * T * (u - u3 + 0.5 * u2 * u2), v1 * (1.0 - 3.0 * u2 + 2.0 * u3),
                  u < 1.0 ? -v1 * 6.0 * u * (1.0 - u) / T : 0.0};
    }
}

StreamVerdict StreamFollower::take(const StreamSetpoint& sp, double t) noexcept {
    StreamVerdict v;
    if (sp.n != n_) {
        v.reason.format("joints: {} set-point(s) for {} joints", sp.n, n_);
        return v;
    }
    const bool same_clock = streaming_ && sp.client == client_;
    if (same_clock && !(sp.t_s > last_stamp_)) {
        v.reason.format("stale: time stamp {:.6f} s is not after the last taken {:.6f} s", sp.t_s, last_stamp_);
        return v;
    }
    // Where its stamp lies on the trajectory's clock: the smallest delay so far (this one's if
    // it is smaller, or the first of a clock), grown by the leak since the last take.
    const double delay = t - sp.t_s;
    const double offset = same_clock ? std::min(offset_ + kOffsetLeak * (t - t_taken_), delay) : delay;
    const double dt = t - (sp.t_s + offset);  // ≥ 0: how far to extrapolate it to this cycle
    std::array<JointSetpoint, kMaxModules> now{};
    evaluate(t, std::span<JointSetpoint>(now.data(), n_));
    for (std::size_t k = 0; k < n_; ++k) {
        const JointSetpoint s = extrapolate(sp.joint[k], dt);
        const double dq = s.position - now[k].position;
        if (!(std::abs(dq) <= o_.max_step)) {
            v.reason.format("step: joint {} q {:.6f} rad is {:.6f} rad from the desired {:.6f} rad (max step {} rad)",
                            k + 1, sp.joint[k].position, dq, now[k].position, o_.max_step);
            return v;
        }
        const double dv = s.velocity - now[k].velocity;
        if (!(std::abs(dv) <= o_.max_velocity_step)) {
            v.reason.format(
                "step: joint {} qd {:.6f} rad/s is {:.6f} rad/s from the desired {:.6f} rad/s (max velocity step {} "
                "rad/s)",
                k + 1, sp.joint[k].velocity, dv, now[k].velocity, o_.max_velocity_step);
            return v;
        }
    }
    for (std::size_t k = 0; k < n_; ++k) anchor_[k] = sp.joint[k];
    t_anchor_ = t - dt;
    streaming_ = true;
    client_ = sp.client;
    last_stamp_ = sp.t_s;
    offset_ = offset;
    t_taken_ = t;
    v.taken = true;
    return v;
}

}  // namespace vdc::master
