#include "vdcbus/canopen/si_scaling.hpp"

#include <cmath>
#include <limits>
#include <numbers>

namespace vdc::canopen {

namespace {
template <class Int>
Int round_saturated(double v) noexcept {
    constexpr double lo = static_cast<double>(std::numeric_limits<Int>::min());
    constexpr double hi = static_cast<double>(std::numeric_limits<Int>::max());
    if (!(v == v)) return 0;  // NaN: nothing
    const double r = std::nearbyint(v);
    if (r <= lo) return std::numeric_limits<Int>::min();
    if (r >= hi) return std::numeric_limits<Int>::max();
    return static_cast<Int>(r);
}
// Joint radians per encoder increment, with the direction's sign.
double rad_per_count(const Cia402Scaling& s) noexcept {
    return s.direction * 2.0 * std::numbers::pi / (s.counts_per_revolution * s.gear_ratio);
}
double nm_per_mille(const Cia402Scaling& s) noexcept { return s.direction * s.gear_ratio * s.rated_torque / 1000.0; }
}  // namespace

std::string check_scaling(const Cia402Scaling& s) {
    if (!(s.counts_per_revolution > 0) || !std::isfinite(s.counts_per_revolution))
        return "counts_per_revolution must be > 0 (encoder increments per motor revolution, 0x608F)";
    if (!(s.gear_ratio > 0) || !std::isfinite(s.gear_ratio))
        return "gear_ratio must be > 0 (motor revolutions per joint revolution)";
    if (!std::isfinite(s.position_offset)) return "position_offset must be a finite angle in rad";
    if (s.direction != 1 && s.direction != -1) return "direction must be 1 or -1";
    if (!(s.rated_torque > 0) || !std::isfinite(s.rated_torque))
        return "rated_torque must be > 0 N·m (the motor's rated torque, 0x6076 / 1000)";
    return {};
}

double position_rad(const Cia402Scaling& s, std::int32_t counts) noexcept {
    return s.position_offset + rad_per_count(s) * counts;
}
std::int32_t position_counts(const Cia402Scaling& s, double rad) noexcept {
    return round_saturated<std::int32_t>((rad - s.position_offset) / rad_per_count(s));
}
double velocity_rad_s(const Cia402Scaling& s, std::int32_t counts_per_s) noexcept {
    return rad_per_count(s) * counts_per_s;
}
std::int32_t velocity_counts(const Cia402Scaling& s, double rad_s) noexcept {
    return round_saturated<std::int32_t>(rad_s / rad_per_count(s));
}
double torque_nm(const Cia402Scaling& s, std::int16_t per_mille) noexcept { return nm_per_mille(s) * per_mille; }
std::int16_t torque_per_mille(const Cia402Scaling& s, double nm) noexcept {
    return round_saturated<std::int16_t>(nm / nm_per_mille(s));
}
double position_resolution(const Cia402Scaling& s) noexcept { return std::abs(rad_per_count(s)); }
double torque_resolution(const Cia402Scaling& s) noexcept { return std::abs(nm_per_mille(s)); }

}  // namespace vdc::canopen
