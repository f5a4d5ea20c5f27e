// Set-point checks of the stream's socket thread (stream_check.hpp).
#include "vdcbus/master/stream_check.hpp"

#include <cmath>

#include <fmt/format.h>

namespace vdc::master {

StreamJointLimits stream_limits(const JointLimits& d, double max_acceleration) noexcept {
    return {d.position_min, d.position_max, d.velocity, max_acceleration};
}

std::optional<std::string> check_limits(const StreamSetpoint& sp, std::span<const StreamJointLimits> limits) {
    if (sp.n != limits.size()) return fmt::format("joints: {} set-point(s) for {} joints", sp.n, limits.size());
    for (std::size_t k = 0; k < limits.size(); ++k) {
        const JointSetpoint& j = sp.joint[k];
        const StreamJointLimits& l = limits[k];
        if (!(j.position >= l.position_min && j.position <= l.position_max))
            return fmt::format("position: joint {} q {} rad outside [{}, {}] rad", k + 1, j.position, l.position_min,
                               l.position_max);
        if (!(std::abs(j.velocity) <= l.velocity))
            return fmt::format("velocity: joint {} qd {} rad/s beyond the limit {} rad/s", k + 1, j.velocity, l.velocity);
        if (!(std::abs(j.acceleration) <= l.acceleration))
            return fmt::format("acceleration: joint {} qdd {} rad/s^2 beyond the limit {} rad/s^2", k + 1,
                               j.acceleration, l.acceleration);
    }
    return std::nullopt;
}

std::optional<std::string> StreamValidator::check(const StreamSetpoint& sp) {
    if (any_ && !(sp.t_s > last_stamp_))
        return fmt::format("stale: time stamp {} s is not after the previous {} s", sp.t_s, last_stamp_);
    if (auto why = check_limits(sp, limits_)) return why;
    any_ = true;
    last_stamp_ = sp.t_s;
    return std::nullopt;
}

}  // namespace vdc::master
