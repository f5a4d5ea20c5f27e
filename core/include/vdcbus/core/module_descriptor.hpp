// What a module knows about itself: its frames, its two links and its drive (seed Section III).
// This is everything the module-side control law may use, plus what Communications B and D carry.
#pragma once
#include <string>
#include <vector>

#include "vdcbus/core/types.hpp"

namespace vdc {

// A rigid link: mass, centre of mass and inertia about the centre of mass, all in the link's
// body frame (B_k for the proximal link, T_k for the distal link).
struct RigidBody {
    double mass = 0.0;
    Vec3 com = Vec3::Zero();
    Mat3 inertia = Mat3::Zero();  // tensor about the com, body-frame axes (URDF <inertia> entries)
};

// How a real drive's numbers map to the joint's SI units (docs/robot-file.md). With c encoder
// counts at the motor and the motor torque τ_m:
//   q = direction · 2π · c / (counts_per_revolution · gear_ratio) + position_offset   (rad)
//   τ_m = direction · τ / gear_ratio                                                  (N·m)
// The control law never reads it; joint drivers do. Defaults: nothing given, identity.
struct DriveScaling {
    double counts_per_revolution = 0;  // encoder counts per motor revolution, 0: not given
    double gear_ratio = 1;             // motor revolutions per joint revolution, > 0
    double position_offset = 0;        // rad: the joint position at count 0
    int direction = 1;                 // +1, or -1 when the motor turns against the joint's z axis
    double rated_torque = 0;           // N·m at the motor (CiA 402 0x6076), 0: not given
};

// θ_k = [I_m, k_c, k_v, c] (seed eq. 21): rotor inertia reflected to the joint, Coulomb and
// viscous friction, and a constant offset for asymmetric friction; and the drive's scaling.
struct Drive {
    double rotor_inertia = 0.0;  // kg·m²
    double coulomb = 0.0;        // N·m
    double viscous = 0.0;        // N·m·s/rad
    double offset = 0.0;         // N·m
    DriveScaling scaling;
};

// limits.following_error when a robot file gives none: five times the standard trajectory's
// amplitude for 3 modules, far above what tracking or a recovery ramp produce (docs/robot-file.md).
inline constexpr double kDefaultFollowingError = 0.5;  // rad

struct JointLimits {
    double position_min = 0.0;  // rad
    double position_max = 0.0;  // rad
    double velocity = 0.0;      // rad/s, symmetric
    double torque = 0.0;        // N·m, symmetric
    // |q_d − q| beyond this stops the arm (the master's check, every cycle): a joint that cannot
    // follow (a collision, a slipping gear, a drive applying nothing) is not driven on.
    double following_error = kDefaultFollowingError;  // rad
};

struct ModuleDescriptor {
    std::string name;
    Mat3 mount_R = Mat3::Identity();  // ᵀᵏ⁻¹R_Bᵏ: how the module is bolted to the previous tip
    Pose joint_frame;                 // pose of A_k in B_k at q_k = 0; joint axis = A_k's z
    Pose tip_frame;                   // pose of T_k in A_k (constant)
    RigidBody proximal_link;          // in B_k
    RigidBody distal_link;            // in T_k
    Drive drive;
    JointLimits limits;
    // The URDF roll-pitch-yaw angles a robot file gave for mount_R, joint_frame.R and
    // tip_frame.R. Only the robot-file writer reads them, so that a descriptor read (module →
    // master) reproduces the file's numbers bit for bit; the control law uses the matrices.
    Vec3 mount_rpy = Vec3::Zero();
    Vec3 joint_rpy = Vec3::Zero();
    Vec3 tip_rpy = Vec3::Zero();
};

}  // namespace vdc
