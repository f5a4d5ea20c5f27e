// Trajectory generators (docs/trajectories.md). Every formula has its derivatives written out
// next to it; tests/master/trajectory_test.cpp checks them against finite differences.
#include "vdcbus/master/trajectory.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace vdc::master {
namespace {
constexpr double kTwoPi = 2.0 * 3.14159265358979323846;

void require(bool ok, const std::string& what) {
    if (!ok) throw std::invalid_argument(what);
}
}  // namespace

Quintic quintic_blend(double u) {
    if (u <= 0.0) return {0.0, 0.0, 0.0};
    if (u >= 1.0) return {1.0, 0.0, 0.0};
    const double u2 = u * u, u3 = u2 * u;
    return {u3 * (10.0 - 15.0 * u + 6.0 * u2), 30.0 * u2 * (1.0 - 2.0 * u + u2), 60.0 * u * (1.0 - 3.0 * u + 2.0 * u2)};
}

Trajectory::Trajectory(const TrajectoryOptions& options, std::size_t n) : o_(options), n_(n) {
    require(n >= 1 && n <= kMaxModules, "trajectory: joint count " + std::to_string(n) + " outside 1.." +
                                            std::to_string(kMaxModules));
    switch (o_.kind) {
        case TrajectoryKind::standard: {
            require(std::isfinite(o_.standard_amplitude) && o_.standard_amplitude >= 0.0 && o_.standard_amplitude <= 1.0,
                    "--standard-amplitude must be in [0, 1] rad");
            require(o_.standard_frequency > 0.0 && o_.standard_frequency <= 5.0, "--standard-frequency must be in (0, 5] Hz");
            // Long chains carry much more gravity load per joint (the lever arm and the mass
            // beyond a joint both grow with n): shrink the motion with (6/n)² (docs/trajectories.md).
            const double r = std::min(1.0, 6.0 / static_cast<double>(n));
            const double a = o_.standard_amplitude * r * r;
            for (std::size_t k = 0; k < n; ++k) {
                amplitude_[k] = a;
                frequency_[k] = o_.standard_frequency + o_.standard_frequency_step * static_cast<double>(k);
                require(frequency_[k] > 0.0, "--standard-frequency-step makes a joint frequency ≤ 0");
            }
            break;
        }
        case TrajectoryKind::sine:
            require(std::isfinite(o_.sine_amplitude) && std::abs(o_.sine_amplitude) <= 1.5, "--sine-amplitude must be in [-1.5, 1.5] rad");
            require(o_.sine_frequency > 0.0 && o_.sine_frequency <= 10.0, "--sine-frequency must be in (0, 10] Hz");
            require(o_.sine_ramp_s > 0.0, "--sine-ramp must be > 0 s");
            for (std::size_t k = 0; k < n; ++k) {
                amplitude_[k] = o_.sine_amplitude;
                frequency_[k] = o_.sine_frequency;
            }
            break;
        case TrajectoryKind::quintic:
            require(std::isfinite(o_.quintic_delta) && std::abs(o_.quintic_delta) <= 3.0, "--quintic-delta must be in [-3, 3] rad");
            require(o_.quintic_duration_s > 0.0, "--quintic-duration must be > 0 s");
            break;
        case TrajectoryKind::hold: break;
        case TrajectoryKind::stream: {
            const StreamOptions& so = o_.stream;
            require(std::isfinite(so.timeout_s) && so.timeout_s >= 0.005 && so.timeout_s <= 10.0,
                    "--stream-timeout must be in [0.005, 10] s");
            require(std::isfinite(so.max_step) && so.max_step > 0.0 && so.max_step <= 1.0,
                    "--stream-max-step must be in (0, 1] rad");
            require(std::isfinite(so.max_velocity_step) && so.max_velocity_step > 0.0 && so.max_velocity_step <= 10.0,
                    "--stream-max-velocity-step must be in (0, 10] rad/s");
            require(std::isfinite(so.max_acceleration) && so.max_acceleration > 0.0 && so.max_acceleration <= 1000.0,
                    "--stream-max-acceleration must be in (0, 1000] rad/s^2");
            stream_.emplace(so, n);
            break;
        }
        case TrajectoryKind::csv: {
            const auto& tb = o_.table;
            require(tb.q.size() == n, tb.source + ": has " + std::to_string(tb.q.size()) + " joint columns, the arm has " +
                                          std::to_string(n));
            require(tb.t.size() >= 2, tb.source + ": needs at least 2 rows");
            require(o_.csv_approach_s > 0.0, "--csv-approach must be > 0 s");
            if (o_.interpolation == Interpolation::cubic) {
                // Natural cubic spline: solve for the knot second derivatives (tridiagonal, Thomas).
                const std::size_t N = tb.t.size();
                m_.assign(n, std::vector<double>(N, 0.0));
                std::vector<double> c(N, 0.0), d(N, 0.0);
                for (std::size_t k = 0; k < n; ++k) {
                    const auto& y = tb.q[k];
                    for (std::size_t i = 1; i + 1 < N; ++i) {
                        const double h0 = tb.t[i] - tb.t[i - 1], h1 = tb.t[i + 1] - tb.t[i];
                        const double a = h0, b = 2.0 * (h0 + h1), cc = h1;
                        const double r = 6.0 * ((y[i + 1] - y[i]) / h1 - (y[i] - y[i - 1]) / h0);
                        const double denom = b - a * c[i - 1];
                        c[i] = cc / denom;
                        d[i] = (r - a * d[i - 1]) / denom;
                    }
                    auto& M = m_[k];
                    M[N - 1] = 0.0;
                    for (std::size_t i = N - 2; i >= 1; --i) {
                        M[i] = d[i] - c[i] * M[i + 1];
                        if (i == 1) break;
                    }
                    M[0] = 0.0;
                }
            }
            break;
        }
    }
}

void Trajectory::start(std::span<const double> q0) noexcept {
    for (std::size_t k = 0; k < n_ && k < q0.size(); ++k) q0_[k] = q0[k];
    if (stream_) stream_->start(q0.first(std::min(q0.size(), n_)));
}

void Trajectory::evaluate(double t, std::span<JointSetpoint> out) const noexcept {
    t = std::max(t, 0.0);
    if (stream_) {
        stream_->evaluate(t, out.first(std::min(out.size(), n_)));
        return;
    }
    for (std::size_t k = 0; k < n_ && k < out.size(); ++k) {
        JointSetpoint& s = out[k];
        const double A = amplitude_[k], w = kTwoPi * frequency_[k];
        switch (o_.kind) {
            case TrajectoryKind::hold: s = {q0_[k], 0.0, 0.0}; break;
            case TrajectoryKind::standard:
                // q = q0 + A(1 − cos ωt): starts at q0 with zero velocity.
                s = {q0_[k] + A * (1.0 - std::cos(w * t)), A * w * std::sin(w * t), A * w * w * std::cos(w * t)};
                break;
            case TrajectoryKind::sine: {
                // q = q0 + h(t) A sin ωt with h the quintic ramp (zero velocity at t = 0).
                const double T = o_.sine_ramp_s;
                const Quintic h = quintic_blend(t / T);
                const double sn = std::sin(w * t), cs = std::cos(w * t);
                const double h1 = h.ds / T, h2 = h.dds / (T * T);
                s = {q0_[k] + h.s * A * sn, h1 * A * sn + h.s * A * w * cs,
                     h2 * A * sn + 2.0 * h1 * A * w * cs - h.s * A * w * w * sn};
                break;
            }
            case TrajectoryKind::quintic: {
                const double T = o_.quintic_duration_s, dq = o_.quintic_delta;
                const Quintic b = quintic_blend(t / T);
                s = {q0_[k] + dq * b.s, dq * b.ds / T, dq * b.dds / (T * T)};
                break;
            }
            case TrajectoryKind::csv: evaluate_table(k, t, s); break;
            case TrajectoryKind::stream: break;  // stream_ above
        }
    }
}

void Trajectory::evaluate_table(std::size_t k, double t, JointSetpoint& out) const noexcept {
    const auto& tb = o_.table;
    const auto& y = tb.q[k];
    const double Ta = o_.csv_approach_s;
    if (t < Ta) {  // approach: quintic from the measured q0 to the table's first row
        const double dq = y[0] - q0_[k];
        const Quintic b = quintic_blend(t / Ta);
        out = {q0_[k] + dq * b.s, dq * b.ds / Ta, dq * b.dds / (Ta * Ta)};
        return;
    }
    const double x = tb.t.front() + (t - Ta);
    if (x >= tb.t.back()) {  // past the end: hold the last row
        out = {y.back(), 0.0, 0.0};
        return;
    }
    // Segment i with t[i] ≤ x < t[i+1] (binary search, no allocation).
    const auto it = std::upper_bound(tb.t.begin(), tb.t.end(), x);
    const std::size_t i = static_cast<std::size_t>(it - tb.t.begin()) - 1;
    const double x0 = tb.t[i], x1 = tb.t[i + 1], h = x1 - x0;
    if (o_.interpolation == Interpolation::linear) {
        const double slope = (y[i + 1] - y[i]) / h;
        out = {y[i] + slope * (x - x0), slope, 0.0};
        return;
    }
    const double Mi = m_[k][i], Mj = m_[k][i + 1];
    const double a = x1 - x, b = x - x0;
    const double ci = y[i] / h - Mi * h / 6.0, cj = y[i + 1] / h - Mj * h / 6.0;
    out = {Mi * a * a * a / (6.0 * h) + Mj * b * b * b / (6.0 * h) + ci * a + cj * b,
           -Mi * a * a / (2.0 * h) + Mj * b * b / (2.0 * h) - ci + cj, Mi * a / h + Mj * b / h};
}

}  // namespace vdc::master
