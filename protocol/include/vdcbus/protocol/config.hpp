// Wire profile and fixed-point ranges: the robot file's optional `protocol:` section.
#pragma once
#include <array>
#include <cstdint>
#include <optional>
#include <string_view>

namespace vdc::proto {

enum class Profile : std::uint8_t { compact16 = 0, full32 = 1 };

// The one spelling of each profile, as in robot files, command lines and JSON reports.
inline constexpr std::array<std::string_view, 2> kProfileNames{"compact16", "full32"};
std::string_view to_string(Profile p) noexcept;
// Exact, case-sensitive match of one of kProfileNames; nullopt for anything else.
std::optional<Profile> parse_profile(std::string_view name) noexcept;

// Full-scale values of the compact16 fixed-point fields: a value v is sent as
// round(v / full_scale · 32767) (16 bit) or, for q, round(v / position · 8388607) (24 bit).
// Values outside ±full_scale saturate, set a status bit and are counted; they never wrap.
struct WireScales {
    double position = 4.0 * 3.14159265358979323846;  // rad (24-bit q_k)
    double joint_velocity = 8.0;                      // rad/s (q̇_kr, q̇_k)
    double linear_velocity = 4.0;                     // m/s  (v parts of V, V_r)
    double angular_velocity = 8.0;                    // rad/s (ω parts of V, V_r)
    double gravity = 16.0;                            // m/s² (g in B_k)
    double force = 400.0;                             // N    (f part of F_kr)
    double moment = 100.0;                            // N·m  (m part of F_kr)
    double torque = 100.0;                            // N·m  (D_k)
};

struct ProtocolConfig {
    Profile profile = Profile::compact16;
    WireScales scales;
    std::uint16_t ethertype = 0x88B5;  // IEEE local experimental
    // Master → all destination: multicast (I/G) + locally administered (U/L), "VDC" (docs/protocol.md §2).
    std::array<std::uint8_t, 6> group_mac{0x03, 0x56, 0x44, 0x43, 0x00, 0x01};
};

}  // namespace vdc::proto
