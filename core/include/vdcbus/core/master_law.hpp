// Master side of VDC (seed Steps 2 and 6): kinematics only. The master knows the chain's
// frames (where each joint is, how modules are bolted together) and no link dynamics.
#pragma once
#include <span>
#include <vector>

#include "vdcbus/core/communication.hpp"
#include "vdcbus/core/module_descriptor.hpp"
#include "vdcbus/core/types.hpp"

namespace vdc {

// The kinematic part of a module descriptor: all the master may use.
struct ModuleKinematics {
    Mat3 mount_R = Mat3::Identity();  // ᵀᵏ⁻¹R_Bᵏ
    Pose joint_frame;                 // A_k in B_k at q_k = 0
    Pose tip_frame;                   // T_k in A_k
};
ModuleKinematics kinematics_of(const ModuleDescriptor& d);

struct ChainModel {
    std::size_t n = 0;
    std::vector<Pose> joint_frame;      // per module
    std::vector<Pose> next_frame;       // B_{k+1} in A_k (for k = n: T_n in A_n); ᴬᵏU_Bᵏ⁺¹ is its U
    std::vector<double> lambda;         // λ_k of seed eq. 6
    Vec3 gravity_up_b1 = Vec3::Zero();  // upward gravity in B_1 (correction 1)
};

// gravity: gravitational acceleration in the base frame; base_mount: pose of B_1 in the base.
ChainModel make_chain_model(std::span<const ModuleKinematics> modules, const Vec3& gravity,
                            const Pose& base_mount, double lambda);

// Per-cycle working memory, sized once by make_chain_data (no allocation per cycle).
struct ChainData {
    std::vector<Pose> joint_pose;       // A_k in B_k at this cycle's q_k, ᴮᵏU_Aᵏ's pose (Step 2, reused in Step 6)
    std::vector<Vec6> force_at_base;    // ᴮᵏF_r of this cycle (Step 6)
};
ChainData make_chain_data(const ChainModel& model);

struct JointSetpoint {
    double position = 0.0;      // q_kd
    double velocity = 0.0;      // q̇_kd
    double acceleration = 0.0;  // q̈_kd
};

// Step 2: required joint velocities (eq. 6), body-frame velocities and required velocities
// (eqs. 7, 8), gravity in every B_k, and, if with_accelerations, the analytic required
// accelerations (docs/vdc-math.md, Step 2). q̇ is measured (full32) or re-created by the caller.
void required_velocities(const ChainModel& model, ChainData& data, std::span<const double> q,
                         std::span<const double> qd, std::span<const JointSetpoint> desired,
                         bool with_accelerations, std::span<CommB> b);

// Step 6: force propagation from the tip (ᴮⁿ⁺¹F_r = 0) to the base and the projection
// torques D_k = zᵀ ᴬᵏU_Bᵏ⁺¹ ᴮᵏ⁺¹F_r for Communication D (seed eq. 18, correction 2).
void projection_torques(const ChainModel& model, ChainData& data, std::span<const CommC> c,
                        std::span<CommD> d);

}  // namespace vdc
