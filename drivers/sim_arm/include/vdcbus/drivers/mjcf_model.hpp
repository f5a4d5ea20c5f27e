// A RobotDescription as MuJoCo MJCF text (pure: builds a string, no I/O).
//
// Bodies (world = the base frame), one per module so that n modules nest n + 1 deep (the
// MJCF parser, tinyxml2, refuses elements nested deeper than 100: two bodies per module would
// stop at ~48 modules):
//   m1_proximal    frame B_1, static (welded to the world at base_mount · mount_R): module 1's
//                  proximal link. It never moves, so it does not enter the joint dynamics.
//   m<k>           frame T_k, child of the previous body at mount_R · joint_frame · tip_frame
//                  (B_k = T_{k-1} · mount_R; for k = 1 in m1_proximal at joint_frame ·
//                  tip_frame), with hinge j<k> through A_k's origin about A_k's z (both written
//                  in T_k coordinates), so qpos = 0 is the robot file's zero and the joint
//                  turns as joint_frame·Rz(q). Its inertial is module k's distal link and,
//                  for k < n, module k+1's proximal link, which is rigidly bolted to it
//                  (rigid_union, with the proximal link moved from B_{k+1} into T_k).
// Each body's <inertial> is its mass, com, and inertia about the com as principal axes (quat)
// and moments (diaginertia), diagonalised here (Eigen) from the robot file's tensors. Joint
// armature = rotor_inertia, damping = viscous, frictionloss = coulomb. The offset c is not in
// the model: it is applied as qfrc_applied = τ - c each step (SimArm).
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

// Two rigidly joined bodies given in the same frame as one: masses add, the com is the
// mass-weighted mean, the tensors (each about its own com) move to the common com by the
// parallel-axis theorem and add. Two massless bodies: a's com, the tensors summed.
RigidBody rigid_union(const RigidBody& a, const RigidBody& b);

}  // namespace vdc::drv
