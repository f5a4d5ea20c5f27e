// Desired joint motion q_d(t), q̇_d(t), q̈_d(t) (docs/trajectories.md). Pure: the caller
// passes t (seconds since the first cycle) and the measured start position q0; evaluate()
// allocates nothing (the CSV table is read once at start-up). stream: the motion comes from a
// client's set-points (docs/streaming.md), which the edge hands to stream() between cycles.
#pragma once
#include <array>
#include <cstddef>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "vdcbus/core/master_law.hpp"
#include "vdcbus/master/limits.hpp"
#include "vdcbus/master/stream_follower.hpp"

namespace vdc::master {

enum class TrajectoryKind { standard, hold, sine, quintic, csv, stream };
enum class Interpolation { linear, cubic };

// A table of (t, q_1..q_n) rows with strictly increasing t, as read from a CSV file.
struct TrajectoryTable {
    std::vector<double> t;               // knot times, s
    std::vector<std::vector<double>> q;  // q[joint][row], rad
    std::string source;                  // file name, for messages
};

struct TrajectoryOptions {
    TrajectoryKind kind = TrajectoryKind::standard;
    // standard: A_k = standard_amplitude · min(1, 6/n)², f_k = base + step·(k−1).
    double standard_amplitude = 0.1;        // rad
    double standard_frequency = 0.25;       // Hz (joint 1)
    double standard_frequency_step = 0.05;  // Hz per joint
    // sine: q0 + h(t)·A·sin(2π f t), h a quintic ramp 0 → 1 over the first ramp_s seconds.
    double sine_amplitude = 0.2;  // rad
    double sine_frequency = 0.5;  // Hz
    double sine_ramp_s = 1.0;
    // quintic: q0 → q0 + quintic_delta in quintic_duration_s, zero velocity and acceleration at both ends.
    double quintic_delta = 0.3;  // rad, every joint
    double quintic_duration_s = 3.0;
    // csv: a quintic approach from q0 to the first row in csv_approach_s, then the table.
    TrajectoryTable table;
    Interpolation interpolation = Interpolation::cubic;
    double csv_approach_s = 2.0;
    // stream: set-points from a client on a Unix-domain socket (docs/streaming.md).
    StreamOptions stream;
};

// One fifth-order blend s(u) = 10u³ − 15u⁴ + 6u⁵ on [0, 1] and its derivatives by u.
struct Quintic {
    double s, ds, dds;
};
Quintic quintic_blend(double u);

class Trajectory {
public:
    // n joints (1 … kMaxModules). Throws std::invalid_argument naming the option and range
    // (bad amplitudes, a table with another joint count, fewer than 2 rows, ...).
    Trajectory(const TrajectoryOptions& options, std::size_t n);

    // Fix the start: q0 is the position measured in the first cycle.
    void start(std::span<const double> q0) noexcept;
    // q_d, q̇_d, q̈_d of every joint at t seconds after the start.
    void evaluate(double t, std::span<JointSetpoint> out) const noexcept;

    std::size_t joints() const noexcept { return n_; }
    double amplitude(std::size_t k) const noexcept { return amplitude_[k]; }
    double frequency(std::size_t k) const noexcept { return frequency_[k]; }
    // stream: what takes the client's set-points (nullptr for every other kind).
    StreamFollower* stream() noexcept { return stream_ ? &*stream_ : nullptr; }
    const StreamFollower* stream() const noexcept { return stream_ ? &*stream_ : nullptr; }

private:
    void evaluate_table(std::size_t k, double t, JointSetpoint& out) const noexcept;

    TrajectoryOptions o_;
    std::size_t n_;
    std::array<double, kMaxModules> q0_{};
    std::array<double, kMaxModules> amplitude_{};
    std::array<double, kMaxModules> frequency_{};
    // Natural cubic spline second derivatives at the knots, per joint (cubic interpolation).
    std::vector<std::vector<double>> m_;
    std::optional<StreamFollower> stream_;
};

// Reads "t,q_1,...,q_n" rows (a header line of non-numbers is skipped, '#' lines ignored).
// Throws std::runtime_error naming the file, the line and what is wrong.
TrajectoryTable load_trajectory_csv(const std::string& path);

}  // namespace vdc::master
