#include "vdcbus/core/module_law.hpp"

#include <cmath>

#include "vdcbus/core/rigid_body.hpp"
#include "vdcbus/core/spatial.hpp"

namespace vdc {

namespace {
// The diagonal of K_B, K_T (the gains are diagonal: a Vec6 saves a dense 6×6 product).
Vec6 link_gain(const ControlGains& g) {
    Vec6 k;
    k << g.link_gain_linear, g.link_gain_linear, g.link_gain_linear, g.link_gain_angular, g.link_gain_angular,
        g.link_gain_angular;
    return k;
}

// Floors for the P-function bounds of nominally-zero parameters: a 0.1 kg mass, a 1 cm
// centre-of-mass offset on a 1 kg link, 1e-3 kg·m² of inertia.
Theta13 link_parameter_floor() {
    Theta13 f;
    f << 0.1, 0.01, 0.01, 0.01, 1e-3, 1e-3, 1e-3, 1e-3, 1e-3, 1e-3, 1e-3, 1e-3, 1e-3;
    return f;
}

double sign(double x) { return (x > 0.0) - (x < 0.0); }
}  // namespace

ModuleModel make_module_model(const ModuleDescriptor& d, const ControlGains& g) {
    ModuleModel m;
    m.joint_frame = d.joint_frame;
    m.tip_frame = d.tip_frame;
    m.proximal_gain = link_gain(g);
    m.distal_gain = link_gain(g);
    m.joint_gain = g.joint_gain;
    m.proximal_initial = rigid_body_parameters(d.proximal_link);
    m.distal_initial = rigid_body_parameters(d.distal_link);
    m.joint_initial << d.drive.rotor_inertia, d.drive.coulomb, d.drive.viscous, d.drive.offset;
    m.adaptation = g.adaptation;
    const double rho_link = g.adaptation ? g.link_update_gain : 0.0;
    const double rho_joint = g.adaptation ? g.joint_update_gain : 0.0;
    m.proximal_bounds = bounds_around<13>(m.proximal_initial, link_parameter_floor(), g.bound_fraction, rho_link);
    m.distal_bounds = bounds_around<13>(m.distal_initial, link_parameter_floor(), g.bound_fraction, rho_link);
    const Theta4 joint_floor(0.01, 0.1, 0.1, 0.1);
    m.joint_bounds = bounds_around<4>(m.joint_initial, joint_floor, g.bound_fraction, rho_joint);
    return m;
}

ModuleData make_module_data(const ModuleModel& model, double dt, double cutoff_hz) {
    ModuleData data;
    data.proximal_estimate = model.proximal_initial;
    data.distal_estimate = model.distal_initial;
    data.joint_estimate = model.joint_initial;
    for (auto& f : data.required_acceleration_filter) f.configure(cutoff_hz, dt);
    return data;
}

CommC required_net_force(const ModuleModel& model, ModuleData& data, double q, double qd,
                         const CommB& b, double dt) {
    const Pose a_in_b = joint_pose(model.joint_frame, q);  // ᴮᵏU_Aᵏ(q_k)'s pose

    // Required accelerations: analytic when B carries them, else re-created (correction 3).
    Vec6 dV_r_b;
    double qdd_r;
    if (b.has_required_acceleration) {
        dV_r_b = b.required_acceleration;
        qdd_r = b.required_joint_acceleration;
    } else {
        for (int i = 0; i < 6; ++i) dV_r_b(i) = data.required_acceleration_filter[i].update(b.required_velocity(i));
        qdd_r = data.required_acceleration_filter[6].update(b.required_joint_velocity);
    }

    // Velocities at A_k (docs/vdc-math.md Step 2 / seed eqs. 9, 10), then at T_k:
    // w = z q̇ + ᴮU_Aᵀ V, w_r = z q̇_r + ᴮU_Aᵀ V_r, dw_r = z q̈_r − Ω(z q̇) ᴮU_Aᵀ V_r + ᴮU_Aᵀ V̇_r.
    // The U transforms are applied in block form (spatial.hpp), never built as 6×6.
    Vec6 w = velocity_to_child(a_in_b, b.velocity);
    w(5) += qd;
    const Vec6 u_v_r = velocity_to_child(a_in_b, b.required_velocity);
    Vec6 w_r = u_v_r;
    w_r(5) += b.required_joint_velocity;
    Vec6 dw_r = velocity_to_child(a_in_b, dV_r_b) - joint_omega_times(qd, u_v_r);
    dw_r(5) += qdd_r;
    const Vec6 v_t = velocity_to_child(model.tip_frame, w);
    const Vec6 v_r_t = velocity_to_child(model.tip_frame, w_r);
    const Vec6 dv_r_t = velocity_to_child(model.tip_frame, dw_r);

    // Gravity in T_k: rotate B_k's by ᴮR_T = ᴮR_A ᴬR_T.
    const Vec3 g_t = model.tip_frame.R.transpose() * (a_in_b.R.transpose() * b.gravity_up);

    // Seed eqs. 11-14.
    const Regressor13 y_b = rigid_body_regressor(dV_r_b, b.velocity.tail<3>(), b.required_velocity, b.gravity_up);
    const Regressor13 y_t = rigid_body_regressor(dv_r_t, v_t.tail<3>(), v_r_t, g_t);
    const Vec6 e_b = b.required_velocity - b.velocity;
    const Vec6 e_t = v_r_t - v_t;
    const Vec6 f_b = regressor_times(y_b, data.proximal_estimate) + model.proximal_gain.cwiseProduct(e_b);
    const Vec6 f_t = regressor_times(y_t, data.distal_estimate) + model.distal_gain.cwiseProduct(e_t);

    // Eqs. 15, 16: adapt after use, so this cycle's force uses θ̂(t).
    if (model.adaptation) {
        p_function_update<13>(data.proximal_estimate, regressor_transpose_times(y_b, e_b), model.proximal_bounds, dt);
        p_function_update<13>(data.distal_estimate, regressor_transpose_times(y_t, e_t), model.distal_bounds, dt);
    }

    // Eq. 17 and, for Step 8, the distal link's own share of the joint torque (correction 2).
    const Vec6 f_t_at_a = force_to_parent(model.tip_frame, f_t);  // ᴬᵏU_Tᵏ ᵀᵏF*_r
    data.distal_projection = f_t_at_a(5);                          // zᵀ (·)
    data.joint_velocity = qd;
    data.required_joint_velocity = b.required_joint_velocity;
    data.required_joint_acceleration = qdd_r;
    data.proximal_velocity_error = e_b;
    data.tip_velocity = v_t;
    data.tip_required_velocity = v_r_t;
    data.distal_required_net_force = f_t;

    CommC c;
    c.required_net_force = f_b + force_to_parent(a_in_b, f_t_at_a);  // ᴮᵏF*_r + ᴮᵏU_Tᵏ ᵀᵏF*_r
    return c;
}

double joint_control_torque(const ModuleModel& model, ModuleData& data, const CommD& d, double dt) {
    const double qd_r = data.required_joint_velocity;
    const double e = qd_r - data.joint_velocity;
    const Theta4 y(data.required_joint_acceleration, sign(qd_r), qd_r, 1.0);  // eq. 20
    // Eq. 19 with the projection torque of correction 2: zᵀ ᴬᵏF_r = own distal share + D_k.
    const double tau = y.dot(data.joint_estimate) + data.distal_projection + d.projection_torque + model.joint_gain * e;
    if (model.adaptation) p_function_update<4>(data.joint_estimate, y * e, model.joint_bounds, dt);  // eqs. 22, 23
    return tau;
}

}  // namespace vdc
