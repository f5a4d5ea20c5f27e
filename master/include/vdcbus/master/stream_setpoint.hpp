// What crosses the real-time boundary of --trajectory stream:SOCKET (docs/streaming.md): the
// set-points the socket thread hands to the control cycle, and the notices (replies, the arm's
// state) the cycle hands back. Both go through rt::SpscRing, so both are fixed-size records.
#pragma once
#include <array>
#include <cstdint>
#include <string>
#include <type_traits>

#include "vdcbus/core/master_law.hpp"
#include "vdcbus/master/limits.hpp"
#include "vdcbus/master/recovery_event.hpp"

namespace vdc::master {

// The stream's options (vdc-master --stream-*), defaults documented in docs/streaming.md.
struct StreamOptions {
    std::string socket;  // the Unix-domain socket's path
    // No set-point taken for this long: the arm decelerates to rest and holds. 0.1 s is 25
    // set-points of the example's 250 Hz, room for a non-real-time client's scheduling hiccups.
    double timeout_s = 0.1;
    // The largest jump a set-point may make in q_d (rad), and in q̇_d (rad/s), against the
    // desired motion the master extrapolated for that cycle. A smooth stream lands within
    // micro-radians of the extrapolation; a jump of 0.01 rad is a 10 N·m kick through the
    // tracking gains.
    double max_step = 0.01;
    double max_velocity_step = 0.2;
    // |q̈| of a set-point (robot descriptors carry no acceleration limit), and the deceleration
    // of the stop on a timeout, rad/s².
    double max_acceleration = 20.0;
};

// The client's set-point for every joint, stamped with its own clock (seconds, increasing).
struct StreamSetpoint {
    std::uint32_t client = 0;  // which connection sent it (replies go to that one only)
    std::uint64_t seq = 0;     // the client's number, echoed in the reply
    double t_s = 0.0;
    std::uint32_t n = 0;
    std::array<JointSetpoint, kMaxModules> joint{};
};
static_assert(std::is_trivially_copyable_v<StreamSetpoint>);

// Where the stream stands: starting (no cycle yet, no pose), waiting (the start pose held, no
// set-point yet), streaming, holding (the stream timed out: stopped and held), held (the master
// holds the arm for a lost module: set-points are refused).
enum class StreamMode : std::uint8_t { starting, waiting, streaming, holding, held };
const char* to_string(StreamMode m) noexcept;

using StreamReason = FixedText<160>;

enum class StreamNoticeKind : std::uint8_t { ack, skip, reject, state };
struct StreamNotice {
    StreamNoticeKind kind = StreamNoticeKind::state;
    std::uint32_t client = 0;
    std::uint64_t seq = 0;
    StreamReason reason;  // reject
    // state: the mode, the trajectory time and the desired position (n = 0: none yet).
    StreamMode mode = StreamMode::starting;
    double t_s = 0.0;
    std::uint32_t n = 0;
    std::array<double, kMaxModules> q{};
};
static_assert(std::is_trivially_copyable_v<StreamNotice>);

// A joint's limits as the stream checks them: the descriptor's position and velocity limits
// and the stream's acceleration limit.
struct StreamJointLimits {
    double position_min = 0.0, position_max = 0.0;  // rad
    double velocity = 0.0;                          // rad/s
    double acceleration = 0.0;                      // rad/s²
};

}  // namespace vdc::master
