// The control cycle's side of --trajectory stream:SOCKET (docs/streaming.md): the desired
// motion made from the newest set-point the cycle took. Pure and allocation-free: the edge
// hands it at most one set-point per control period (the newest), and the time.
//
// A set-point describes the motion at its time stamp. The stamp is mapped onto the master's
// trajectory time by the smallest delay seen (t − stamp, slowly forgotten: kOffsetLeak), so
// that how late each one arrives (the client's and the socket's jitter) moves nothing: each is
// extrapolated from its own time to the cycle's.
//
// Between set-points the motion is extrapolated from the last one taken: constant q̈ for
// kAccelerationHorizon, then constant q̇. When none has been taken for the timeout the arm
// stops: q̇ falls to 0 along v(u) = v₁(1 − 3u² + 2u³), u = τ/T, which leaves the position and
// the velocity continuous and peaks at |q̈| = 1.5|v₁|/T ≤ max_acceleration, then holds.
#pragma once
#include <array>
#include <cstddef>
#include <span>

#include "vdcbus/master/stream_setpoint.hpp"

namespace vdc::master {

// How long a set-point's q̈ is extrapolated: 5 periods of a 250 Hz stream. Longer, and a lost
// client's last q̈ (up to max_acceleration) would keep changing q̇ until the timeout.
constexpr double kAccelerationHorizon = 0.02;  // s
// The shortest stop: a stream stopping at rest still blends over this long.
constexpr double kMinStop = 0.05;  // s
// How fast the delay estimate may grow (s per s): follows a client clock up to 1000 ppm slower
// than the master's, while a single late set-point hardly moves it.
constexpr double kOffsetLeak = 1e-3;

struct StreamVerdict {
    bool taken = false;
    StreamReason reason;  // not taken: why
};

class StreamFollower {
public:
    StreamFollower(const StreamOptions& o, std::size_t n) : o_(o), n_(n) {}

    // The first cycle: hold q0 until the first set-point.
    void start(std::span<const double> q0) noexcept;
    // The cycle at trajectory time t takes `sp`, unless its stamp is not newer than the last
    // taken from the same client, or it would jump q_d or q̇_d by more than max_step /
    // max_velocity_step. A set-point of another client (a new connection) starts a new clock.
    StreamVerdict take(const StreamSetpoint& sp, double t) noexcept;
    void evaluate(double t, std::span<JointSetpoint> out) const noexcept;
    StreamMode mode(double t) const noexcept;
    // When the stop after a timeout ends (trajectory time; meaningful once holding).
    double stop_end() const noexcept;

private:
    // The motion of joint k dt after the anchor, before the timeout (extrapolation).
    JointSetpoint extrapolate(std::size_t k, double dt) const noexcept { return extrapolate(anchor_[k], dt); }
    static JointSetpoint extrapolate(const JointSetpoint& a, double dt) noexcept;
    double stop_duration() const noexcept;

    StreamOptions o_;
    std::size_t n_;
    std::array<JointSetpoint, kMaxModules> anchor_{};  // the set-point taken last (or q0 at rest)
    double t_anchor_ = 0.0;                            // the trajectory time its stamp stands for
    bool streaming_ = false;                           // a set-point was taken since start()
    std::uint32_t client_ = 0;                         // whose clock the stamps below are
    double last_stamp_ = 0.0;
    double offset_ = 0.0;  // trajectory time − stamp: the smallest delay seen, leaking upwards
    double t_taken_ = 0.0;  // trajectory time of the last take
};

}  // namespace vdc::master
