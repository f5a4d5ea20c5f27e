// Drive units <-> SI units at the joint. Pure.
//
//   position: increments of the motor encoder (0x6064)  q = offset + dir · 2π · counts / (cpr · G)
//   velocity: increments per second (0x606C)            q̇ = dir · 2π · v / (cpr · G)
//   torque:   per mille of the motor's rated torque (0x6071, 0x6077; rated torque 0x6076 in mN·m)
//                                                       τ = dir · G · rated · ‰ / 1000
// cpr = encoder increments per motor revolution, G = gear ratio (motor revolutions per joint
// revolution), dir = +1 when the joint's positive sense is the motor's, -1 when mounted the
// other way round; offset = the joint angle at which the encoder reads 0. The gear is taken as
// ideal (torque times G, no efficiency).
#pragma once
#include <cstdint>
#include <string>

namespace vdc::canopen {

struct Cia402Scaling {
    double counts_per_revolution = 0;  // increments per motor revolution (> 0)
    double gear_ratio = 1;             // motor revolutions per joint revolution (> 0)
    double position_offset = 0;        // rad
    int direction = 1;                 // +1 or -1
    double rated_torque = 0;           // N·m at the motor (> 0)
};

// Empty if usable; else what is wrong, naming the field and the allowed range.
std::string check_scaling(const Cia402Scaling& s);

double position_rad(const Cia402Scaling& s, std::int32_t counts) noexcept;
std::int32_t position_counts(const Cia402Scaling& s, double rad) noexcept;  // rounded, saturated
double velocity_rad_s(const Cia402Scaling& s, std::int32_t counts_per_s) noexcept;
std::int32_t velocity_counts(const Cia402Scaling& s, double rad_s) noexcept;  // rounded, saturated
double torque_nm(const Cia402Scaling& s, std::int16_t per_mille) noexcept;
std::int16_t torque_per_mille(const Cia402Scaling& s, double nm) noexcept;  // rounded, saturated
// One increment in rad at the joint, and one per mille in N·m at the joint.
double position_resolution(const Cia402Scaling& s) noexcept;
double torque_resolution(const Cia402Scaling& s) noexcept;

}  // namespace vdc::canopen
