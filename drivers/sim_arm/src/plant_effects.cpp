#include "vdcbus/drivers/plant_effects.hpp"

#include <cmath>
#include <numbers>

#include <spdlog/fmt/fmt.h>

namespace vdc::drv {

double PlantEffects::encoder_step() const noexcept {
    if (!encoder()) return 0.0;
    return 2.0 * std::numbers::pi / (static_cast<double>(encoder_lines) * encoder_edges * gear_ratio);
}

PlantEffects ideal_plant() { return {}; }

PlantEffects realistic_plant() {
    PlantEffects p;
    // The seed paper's module: 2000-line encoder on the motor, 1:100 harmonic drive; the
    // amplifier decodes quadrature (4 edges a line): 800 000 counts per joint turn.
    p.gear_ratio = 100.0;
    p.encoder_lines = 2000;
    p.encoder_edges = 4;
    // Typical values (docs/sim-arm.md says why each): about 0.6 counts of edge jitter, and
    // 0.5 % of the 11 N·m peak for a current-sense torque estimate.
    p.position_noise = 5e-6;
    p.torque_noise = 0.05;
    p.extra_coulomb = 0.1;
    p.extra_viscous = 0.2;
    p.ripple = 0.02;
    p.ripple_cycles = 24;
    // Harmonic drives of the CSF/CSG-17..25 class: torsional stiffness of order 1e4 N·m/rad.
    p.joint_stiffness = 1.0e4;
    p.joint_damping = 2.0;
    p.current_lag_s = 0.3e-3;
    return p;
}

std::string check_plant(const PlantEffects& p) {
    const auto finite_nonneg = [](double v) { return std::isfinite(v) && v >= 0.0; };
    if (!(std::isfinite(p.gear_ratio) && p.gear_ratio >= 1.0 && p.gear_ratio <= 1e4))
        return fmt::format("--gear-ratio {} is outside [1, 10000]", p.gear_ratio);
    if (p.encoder_lines < 0 || p.encoder_lines > 1'000'000)
        return fmt::format("--encoder-lines {} is outside [0, 1000000] (0 = exact position)", p.encoder_lines);
    if (p.encoder_edges != 1 && p.encoder_edges != 2 && p.encoder_edges != 4)
        return fmt::format("--encoder-edges {} is not 1, 2 or 4", p.encoder_edges);
    if (!finite_nonneg(p.position_noise) || p.position_noise > 0.1)
        return fmt::format("--position-noise {} is outside [0, 0.1] rad", p.position_noise);
    if (!finite_nonneg(p.torque_noise) || p.torque_noise > 100.0)
        return fmt::format("--torque-noise {} is outside [0, 100] N·m", p.torque_noise);
    if (!finite_nonneg(p.extra_coulomb) || p.extra_coulomb > 1000.0)
        return fmt::format("--extra-coulomb {} is outside [0, 1000] N·m", p.extra_coulomb);
    if (!finite_nonneg(p.extra_viscous) || p.extra_viscous > 1000.0)
        return fmt::format("--extra-viscous {} is outside [0, 1000] N·m·s/rad", p.extra_viscous);
    if (!finite_nonneg(p.ripple) || p.ripple > 0.5)
        return fmt::format("--ripple {} is outside [0, 0.5] (a fraction of the torque)", p.ripple);
    if (p.ripple_cycles < 0 || p.ripple_cycles > 1000)
        return fmt::format("--ripple-cycles {} is outside [0, 1000] per motor revolution", p.ripple_cycles);
    if (!finite_nonneg(p.joint_stiffness) || p.joint_stiffness > 1e8)
        return fmt::format("--joint-stiffness {} is outside [0, 1e8] N·m/rad (0 = rigid)", p.joint_stiffness);
    if (!finite_nonneg(p.joint_damping) || p.joint_damping > 1e4)
        return fmt::format("--joint-damping {} is outside [0, 10000] N·m·s/rad", p.joint_damping);
    if (!finite_nonneg(p.current_lag_s) || p.current_lag_s > 0.1)
        return fmt::format("--current-lag {} ms is outside [0, 100] ms", p.current_lag_s * 1e3);
    return "";
}

}  // namespace vdc::drv
