// The socket thread's check of each set-point before it reaches the control cycle
// (docs/streaming.md, "Checks"): every joint within its position, velocity and acceleration
// limits, the time stamp after the previous one of the connection. Pure.
#pragma once
#include <optional>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "vdcbus/core/module_descriptor.hpp"
#include "vdcbus/master/stream_setpoint.hpp"

namespace vdc::master {

// The stream's limits of one joint: the descriptor's position and velocity, the stream's q̈.
StreamJointLimits stream_limits(const JointLimits& descriptor, double max_acceleration) noexcept;

// Why `sp` is refused ("position: joint 2 q 3.1 rad outside [-2.9, 2.9] rad"), or nullopt.
std::optional<std::string> check_limits(const StreamSetpoint& sp, std::span<const StreamJointLimits> limits);

// Per connection: limits, then time stamps strictly increasing among the set-points it passed.
class StreamValidator {
public:
    explicit StreamValidator(std::vector<StreamJointLimits> limits) : limits_(std::move(limits)) {}
    // nullopt: passed (and its stamp is now the one to beat); else why not.
    std::optional<std::string> check(const StreamSetpoint& sp);
    std::size_t joints() const noexcept { return limits_.size(); }

private:
    std::vector<StreamJointLimits> limits_;
    bool any_ = false;
    double last_stamp_ = 0.0;
};

}  // namespace vdc::master
