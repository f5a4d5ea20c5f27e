#include "vdcbus/core/master_law.hpp"

#include <cassert>

#include "vdcbus/core/spatial.hpp"

namespace vdc {

ModuleKinematics kinematics_of(const ModuleDescriptor& d) { return {d.mount_R, d.joint_frame, d.tip_frame}; }

ChainModel make_chain_model(std::span<const ModuleKinematics> modules, const Vec3& gravity,
                            const Pose& base_mount, double lambda) {
    ChainModel m;
    m.n = modules.size();
    for (std::size_t k = 0; k < m.n; ++k) {
        m.joint_frame.push_back(modules[k].joint_frame);
        // T_k is bolted to B_{k+1} with a pure rotation (the standard interface).
        Pose next = modules[k].tip_frame;
        if (k + 1 < m.n) next = next * Pose{modules[k + 1].mount_R, Vec3::Zero()};
        m.next_frame.push_back(next);
        m.lambda.push_back(lambda);
    }
    m.gravity_up_b1 = base_mount.R.transpose() * (-gravity);
    return m;
}

ChainData make_chain_data(const ChainModel& model) {
    ChainData d;
    d.joint_pose.assign(model.n, Pose{});
    d.force_at_base.assign(model.n, Vec6::Zero());
    return d;
}

void required_velocities(const ChainModel& model, ChainData& data, std::span<const double> q,
                         std::span<const double> qd, std::span<const JointSetpoint> desired,
                         bool with_accelerations, std::span<CommB> b) {
    assert(q.size() == model.n && qd.size() == model.n && desired.size() == model.n && b.size() == model.n);
    // B_1 is bolted to the base: ᴮ¹V = ᴮ¹V_r = d/dt ᴮ¹V_r = 0.
    Vec6 v = Vec6::Zero(), v_r = Vec6::Zero(), dv_r = Vec6::Zero();
    Vec3 g_up = model.gravity_up_b1;
    for (std::size_t k = 0; k < model.n; ++k) {
        const double qd_r = desired[k].velocity + model.lambda[k] * (desired[k].position - q[k]);  // eq. 6
        const double qdd_r = desired[k].acceleration + model.lambda[k] * (desired[k].velocity - qd[k]);
        CommB& out = b[k];
        out.velocity = v;
        out.required_velocity = v_r;
        out.required_joint_velocity = qd_r;
        out.gravity_up = g_up;
        out.has_required_acceleration = with_accelerations;
        out.required_acceleration = with_accelerations ? dv_r : Vec6::Zero();
        out.required_joint_acceleration = with_accelerations ? qdd_r : 0.0;

        const Pose a_in_b = joint_pose(model.joint_frame[k], q[k]);
        data.joint_pose[k] = a_in_b;
        // Velocities at A_k, then across the fixed interface to B_{k+1} (eqs. 7, 8):
        // w = z q̇ + ᴮU_Aᵀ V, w_r = z q̇_r + ᴮU_Aᵀ V_r, dw_r = z q̈_r − Ω(z q̇) ᴮU_Aᵀ V_r + ᴮU_Aᵀ V̇_r.
        // The U transforms are applied in block form (spatial.hpp), never built as 6×6.
        const Pose& next = model.next_frame[k];
        Vec6 w = velocity_to_child(a_in_b, v);
        w(5) += qd[k];
        const Vec6 u_v_r = velocity_to_child(a_in_b, v_r);
        Vec6 w_r = u_v_r;
        w_r(5) += qd_r;
        v = velocity_to_child(next, w);
        v_r = velocity_to_child(next, w_r);
        if (with_accelerations) {  // only B of full32 carries them
            Vec6 dw_r = velocity_to_child(a_in_b, dv_r) - joint_omega_times(qd[k], u_v_r);
            dw_r(5) += qdd_r;
            dv_r = velocity_to_child(next, dw_r);
        }
        g_up = next.R.transpose() * (a_in_b.R.transpose() * g_up);
    }
}

void projection_torques(const ChainModel& model, ChainData& data, std::span<const CommC> c,
                        std::span<CommD> d) {
    assert(c.size() == model.n && d.size() == model.n);
    Vec6 downstream = Vec6::Zero();  // ᴮᵏ⁺¹F_r, zero beyond the free tip
    for (std::size_t i = model.n; i-- > 0;) {
        const Vec6 at_a = force_to_parent(model.next_frame[i], downstream);  // ᴬᵏU_Bᵏ⁺¹ ᴮᵏ⁺¹F_r
        d[i].projection_torque = at_a(5);                                    // zᵀ (·)
        data.force_at_base[i] = c[i].required_net_force + force_to_parent(data.joint_pose[i], at_a);
        downstream = data.force_at_base[i];
    }
}

}  // namespace vdc
