// The virtual arm's "true" parameters: the robot file's, each changed by up to a fraction F
// (uniform, reproducible from a seed), so that an adaptive controller has something to learn.
// Pure: no I/O, no clock; the same (robot, F, seed) gives the same result on every machine.
#pragma once
#include <cstdint>

#include "vdcbus/robot/robot_description.hpp"

namespace vdc::drv {

// For every link: mass × (1+u); centre of mass + a vector with each component in
// [-F|com|, F|com|]; principal moments of inertia × (1+u_j) each, about principal axes turned
// by a random rotation of at most F·0.1 rad (the triangle inequality I1 ≤ I2 + I3 is kept by
// clipping the largest moment, which only shrinks its change). For every drive: rotor inertia,
// Coulomb, viscous and offset × (1+u). Each u is uniform in [-F, F]. F must be in [0, 1).
// Limits, frames and gravity are not changed: the geometry of a bolted arm is known.
RobotDescription perturb_robot(const RobotDescription& nominal, double fraction, std::uint64_t seed);

// The largest rotation applied to principal axes, as a multiple of F (rad).
inline constexpr double principal_axis_turn_per_fraction = 0.1;

}  // namespace vdc::drv
