// The non-ideal effects of the virtual arm's plant (docs/sim-arm.md "The plant"): each a
// separate setting, all off in `ideal` (the arm as before: exact sensors, the file's friction,
// rigid joints, an instantaneous drive), all on with documented values in `realistic`.
// Pure data; the effects themselves live in encoder_model, gaussian_stream, drive_torque,
// elastic_joint and plant_sensors, and are applied by SimArm (the drive and the joint) and
// SimServer (the sensors, on what it publishes).
#pragma once
#include <cstdint>
#include <string>

namespace vdc::drv {

struct PlantEffects {
    // Drive geometry, used by the encoder (counts per joint turn) and the ripple (motor angle).
    double gear_ratio = 100.0;  // motor revolutions per joint revolution

    // 1. Encoder on the motor shaft: lines (pulses per motor revolution; 0 = exact position)
    //    decoded on `edges` edges per line (4 = quadrature), so one count is
    //    2π / (lines · edges · gear_ratio) rad of joint angle.
    int encoder_lines = 0;
    int encoder_edges = 4;
    // 2. Gaussian sensor noise, σ: on the position (rad, before the encoder's quantisation) and
    //    on the reported (applied) torque (N·m).
    double position_noise = 0.0;
    double torque_noise = 0.0;
    // 3. Friction the robot file does not model, added to the joint: Coulomb (N·m) and viscous
    //    (N·m·s/rad), on top of the file's (perturbed) k_c, k_v.
    double extra_coulomb = 0.0;
    double extra_viscous = 0.0;
    // 4. Torque ripple: the drive delivers τ (1 + a sin(cycles · motor angle)), a = ripple.
    double ripple = 0.0;
    int ripple_cycles = 0;  // per motor revolution
    // 5. Elastic joint: a spring-damper between the motor (the file's rotor inertia) and the
    //    link; 0 stiffness = rigid.
    double joint_stiffness = 0.0;  // N·m/rad
    double joint_damping = 0.0;    // N·m·s/rad
    // 6. Current loop: first-order lag of the delivered torque behind the command, s (0 = none).
    double current_lag_s = 0.0;
    // 7. Saturation at limits.torque is always on (it was in the ideal plant already): the
    //    command is clipped, and with drive effects on also the drive's output (after ripple).

    // Seed of the noise streams (vdc-sim-arm's --seed, shared with --perturb; every effect
    // draws from its own stream, gaussian_stream.hpp).
    std::uint64_t seed = 1;

    bool encoder() const noexcept { return encoder_lines > 0; }
    bool elastic() const noexcept { return joint_stiffness > 0.0; }
    // Any effect on the torque path or the joint (SimArm's part).
    bool drive_effects() const noexcept {
        return extra_coulomb > 0.0 || extra_viscous > 0.0 || (ripple > 0.0 && ripple_cycles > 0) || elastic() ||
               current_lag_s > 0.0;
    }
    // Any effect on what is reported (SimServer's part).
    bool sensor_effects() const noexcept { return encoder() || position_noise > 0.0 || torque_noise > 0.0; }
    // One encoder count in joint radians (0 without an encoder).
    double encoder_step() const noexcept;
};

// The substep length vdc-sim-arm aims at for elastic joints: ω h at the highest resonance.
inline constexpr double kElasticSubstepOmegaH = 0.25;

PlantEffects ideal_plant();
// The documented defaults of `--plant realistic` (docs/sim-arm.md, with their sources).
PlantEffects realistic_plant();

// "" if every value is in its range, else a message naming the setting, its value and the range.
std::string check_plant(const PlantEffects& p);

}  // namespace vdc::drv
