#include "vdcbus/protocol/quantize.hpp"

#include <cmath>
#include <limits>

namespace vdc::proto {

std::int32_t quantize(double v, double full_scale, std::int32_t max_code, std::uint32_t& saturated) {
    if (std::isnan(v)) { ++saturated; return 0; }
    const double x = v / full_scale * static_cast<double>(max_code);
    if (x > static_cast<double>(max_code)) { ++saturated; return max_code; }
    if (x < -static_cast<double>(max_code)) { ++saturated; return -max_code; }
    return static_cast<std::int32_t>(std::lround(x));  // half away from zero
}

float to_wire_f32(double v, std::uint32_t& saturated) {
    constexpr double fmax = static_cast<double>(std::numeric_limits<float>::max());
    if (std::isnan(v)) { ++saturated; return 0.0f; }
    if (v > fmax) { ++saturated; return std::numeric_limits<float>::max(); }
    if (v < -fmax) { ++saturated; return -std::numeric_limits<float>::max(); }
    return static_cast<float>(v);
}

const char* invalid_scale(const WireScales& s) {
    const struct { const char* name; double v; } fields[] = {
        {"position", s.position}, {"joint_velocity", s.joint_velocity}, {"linear_velocity", s.linear_velocity},
        {"angular_velocity", s.angular_velocity}, {"gravity", s.gravity}, {"force", s.force},
        {"moment", s.moment}, {"torque", s.torque}};
    for (const auto& f : fields)
        if (!std::isfinite(f.v) || !(f.v > 0.0)) return f.name;
    return nullptr;
}

bool scales_valid(const WireScales& s) { return invalid_scale(s) == nullptr; }

Error validate(const ProtocolConfig& cfg) {
    if (cfg.profile != Profile::compact16 && cfg.profile != Profile::full32) return Error::bad_profile;
    return scales_valid(cfg.scales) ? Error::ok : Error::bad_config;
}

}  // namespace vdc::proto
