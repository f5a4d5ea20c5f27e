// The values exchanged in one control cycle (seed Section IV-A), in physical units.
// These are what crosses the bus; protocol/ encodes them, the control law consumes them.
#pragma once
#include "vdcbus/core/types.hpp"

namespace vdc {

// Communication A (Step 1): module k → master.
struct CommA {
    double joint_position = 0.0;      // q_k, rad
    bool has_joint_velocity = false;  // full32 only; compact16 re-creates q̇_k in the master
    double joint_velocity = 0.0;      // q̇_k, rad/s
};

// Communication B (Step 3): master → module k. Body-frame quantities in B_k.
struct CommB {
    Vec6 velocity = Vec6::Zero();           // ᴮᵏV
    Vec6 required_velocity = Vec6::Zero();  // ᴮᵏV_r
    double required_joint_velocity = 0.0;   // q̇_kr (seed eq. 6)
    Vec3 gravity_up = Vec3::Zero();         // upward gravity vector in B_k (correction 1, docs/vdc-math.md)
    // full32 (and in-process): analytic accelerations; compact16 re-creates them in the module.
    bool has_required_acceleration = false;
    Vec6 required_acceleration = Vec6::Zero();  // d/dt ᴮᵏV_r
    double required_joint_acceleration = 0.0;   // q̈_kr
};

// Communication C (Step 5): module k → master.
struct CommC {
    Vec6 required_net_force = Vec6::Zero();  // F_kr (seed eq. 17), in B_k
};

// Communication D (Step 7): master → module k. VDC only: the ctc/pid baselines send the joint
// torque itself in D, as proto::JointTorqueCommand (protocol/cyclic.hpp, same wire bytes).
struct CommD {
    // D_k = zᵀ ᴬᵏU_Bᵏ⁺¹ ᴮᵏ⁺¹F_r: the downstream part of the projection torque
    // (correction 2 of docs/vdc-math.md); the module adds its own distal link's share.
    double projection_torque = 0.0;  // N·m
};

}  // namespace vdc
