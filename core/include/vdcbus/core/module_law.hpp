// Module side of VDC (seed Steps 4 and 8). A module sees only its own descriptor, its own
// joint measurement and what Communications B and D carry: nothing here knows about the
// rest of the chain.
#pragma once
#include "vdcbus/core/communication.hpp"
#include "vdcbus/core/control_gains.hpp"
#include "vdcbus/core/module_descriptor.hpp"
#include "vdcbus/core/p_function.hpp"
#include "vdcbus/core/signal_recreation.hpp"
#include "vdcbus/core/types.hpp"

namespace vdc {

// Constants derived once from the module's own descriptor.
struct ModuleModel {
    Pose joint_frame;          // A_k in B_k at q = 0
    Pose tip_frame;            // T_k in A_k (constant); ᴬᵏU_Tᵏ is its U
    Vec6 proximal_gain;        // K_Bk (seed eq. 11), diagonal: its diagonal
    Vec6 distal_gain;          // K_Tk (seed eq. 12), diagonal: its diagonal
    double joint_gain = 0.0;   // k_k (seed eq. 19)
    ParameterBounds<13> proximal_bounds;
    ParameterBounds<13> distal_bounds;
    ParameterBounds<4> joint_bounds;
    Theta13 proximal_initial;  // θ̂_Bk(0) from the descriptor
    Theta13 distal_initial;    // θ̂_Tk(0)
    Theta4 joint_initial;      // θ̂_k(0) = [I_m, k_c, k_v, c]
    bool adaptation = false;
};

// What changes from cycle to cycle: estimates, and what Step 4 leaves for Step 8.
struct ModuleData {
    Theta13 proximal_estimate;
    Theta13 distal_estimate;
    Theta4 joint_estimate;
    // Kept from Step 4 of this cycle for Step 8.
    double joint_velocity = 0.0;           // q̇_k
    double required_joint_velocity = 0.0;  // q̇_kr
    double required_joint_acceleration = 0.0;
    double distal_projection = 0.0;        // zᵀ ᴬᵏU_Tᵏ ᵀᵏF*_r (correction 2, docs/vdc-math.md)
    // Re-creation of d/dt ᴮᵏV_r and q̈_kr when B does not carry them (compact16).
    FilteredDerivative required_acceleration_filter[7];
    // Diagnostics of the last cycle (virtual power flow test, logging).
    Vec6 proximal_velocity_error = Vec6::Zero();  // ᴮᵏV_r − ᴮᵏV
    Vec6 tip_velocity = Vec6::Zero();             // ᵀᵏV
    Vec6 tip_required_velocity = Vec6::Zero();    // ᵀᵏV_r
    Vec6 distal_required_net_force = Vec6::Zero();  // ᵀᵏF*_r
};

ModuleModel make_module_model(const ModuleDescriptor& descriptor, const ControlGains& gains);
ModuleData make_module_data(const ModuleModel& model, double dt, double recreation_cutoff_hz = 100.0);

// Step 4: from the module's joint measurement (q_k, q̇_k) and Communication B, the required
// net forces of both links (seed eqs. 9-16) and F_kr (eq. 17) for Communication C.
// dt is the control period (adaptation step and signal re-creation).
CommC required_net_force(const ModuleModel& model, ModuleData& data, double joint_position,
                         double joint_velocity, const CommB& b, double dt);

// Step 8: the joint control torque (seed eqs. 19-23) from Communication D.
double joint_control_torque(const ModuleModel& model, ModuleData& data, const CommD& d, double dt);

}  // namespace vdc
