// A RobotDescription as MuJoCo MJCF text (pure: builds a string, no I/O).
//
// Bodies (world = the base frame):
//   m<k>_proximal  frame B_k, welded to its parent (the world for k = 1, at base_mount ·
//                  mount_R; else the previous distal body, i.e. T_{k-1}, turned by mount_R).
//   m<k>_distal    frame T_k, child of m<k>_proximal at joint_frame · tip_frame, with hinge
//                  j<k> through A_k's origin about A_k's z (both written in T_k coordinates),
//                  so qpos = 0 is the robot file's zero and the joint turns as joint_frame·Rz(q).
// Each body's <inertial> is the link's mass, com, and its inertia about the com as principal
// axes (quat) and moments (diaginertia), computed here from the robot file's tensor. Joint armature = rotor_inertia,
// damping = viscous, frictionloss = coulomb. The offset c is not in the model: it is applied
// as qfrc_applied = τ - c each step (SimArm).
#pragma once
#include <string>

#include "vdcbus/robot/robot_description.hpp"

namespace vdc::drv {

enum class Integrator { rk4, euler, implicit };

struct MjcfOptions {
    double timestep_s = 0.5e-3;
    Integrator integrator = Integrator::rk4;
};

std::string robot_to_mjcf(const RobotDescription& robot, const MjcfOptions& options);

const char* integrator_name(Integrator i);  // "RK4", "Euler", "implicit" (MJCF spelling)

}  // namespace vdc::drv
