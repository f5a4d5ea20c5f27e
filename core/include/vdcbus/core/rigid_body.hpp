// Rigid-body dynamics in a body frame {A} that need not sit at the centre of mass
// (seed eqs. 3-4; matrices from docs/vdc-math.md). All per-cycle functions are fixed-size.
#pragma once
#include "vdcbus/core/module_descriptor.hpp"
#include "vdcbus/core/types.hpp"

namespace vdc {

// θ_A = [m, m r_x, m r_y, m r_z, m r_x², m r_y², m r_z²,
//        m r_x r_y − I_xy, m r_x r_z − I_xz, m r_y r_z − I_yz, I_xx, I_yy, I_zz]   (seed eq. 4)
Theta13 rigid_body_parameters(const RigidBody& body);

// M_A, C_A(ω), G_A straight from (m, r, I_c): the direct form the regressor is tested against.
Mat6 mass_matrix(const RigidBody& body);
Mat6 coriolis_matrix(const RigidBody& body, const Vec3& omega);
Vec6 gravity_force(const RigidBody& body, const Vec3& gravity_up);

// Y_A of seed eq. 4 in closed form: Y_A θ_A = M_A d/dt V_r + C_A(ω) V_r + G_A, where ω is the
// measured angular velocity of {A}, V_r and its derivative are required values, and
// gravity_up is the upward gravity vector (minus the gravitational acceleration) in {A}.
Regressor13 rigid_body_regressor(const Vec6& required_acceleration, const Vec3& omega,
                                 const Vec6& required_velocity, const Vec3& gravity_up);

// Y θ and Yᵀ e for a regressor of rigid_body_regressor: the same as the dense products, without
// the multiplications by Y's structural zeros (rows 0-2 of columns 4-12, rows 3-5 of column 0).
Vec6 regressor_times(const Regressor13& y, const Theta13& theta);
Theta13 regressor_transpose_times(const Regressor13& y, const Vec6& e);

}  // namespace vdc
