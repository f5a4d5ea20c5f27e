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
        m.next_transform.push_back(force_transform(next));
        m.next_rotation.push_back(next.R);
        m.lambda.push_back(lambda);
    }
    m.gravity_up_b1 = base_mount.R.transpose() * (-gravity);
    return m;
}

ChainData make_chain_data(const ChainModel& model) {
    ChainData d;
    d.joint_transform.assign(model.n, Mat6::Identity());
    d.force_at_base.assign(model.n, Vec6::Zero());
    return d;
}

void required_velocities(const ChainModel& model, ChainData& data, std::span<const double> q,
                         std::span<const double> qd, std::span<const JointSetpoint> desired,
                         bool with_accelerations, std::span<CommB> b) {
    assert(q.size() == model.n && qd.size() == model.n && desired.size() == model.n && b.size() == model.n);
    const Vec6 z = joint_axis();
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
        const Mat6 u_ba = force_transform(a_in_b);
        data.joint_transform[k] = u_ba;
        // Velocities at A_k, then across the fixed interface to B_{k+1} (eqs. 7, 8).
        const Vec6 w = z * qd[k] + u_ba.transpose() * v;
        const Vec6 w_r = z * qd_r + u_ba.transpose() * v_r;
        const Vec6 dw_r = z * qdd_r - omega_operator(Vec3(0.0, 0.0, qd[k])) * u_ba.transpose() * v_r +
                          u_ba.transpose() * dv_r;
        const Mat6& u_next = model.next_transform[k];
        v = u_next.transpose() * w;
        v_r = u_next.transpose() * w_r;
        dv_r = u_next.transpose() * dw_r;
        g_up = (a_in_b.R * model.next_rotation[k]).transpose() * g_up;
    }
}

void projection_torques(const ChainModel& model, ChainData& data, std::span<const CommC> c,
                        std::span<CommD> d) {
    assert(c.size() == model.n && d.size() == model.n);
    const Vec6 z = joint_axis();
    Vec6 downstream = Vec6::Zero();  // ᴮᵏ⁺¹F_r, zero beyond the free tip
    for (std::size_t i = model.n; i-- > 0;) {
        const Vec6 at_a = model.next_transform[i] * downstream;  // ᴬᵏU_Bᵏ⁺¹ ᴮᵏ⁺¹F_r
        d[i].projection_torque = z.dot(at_a);
        data.force_at_base[i] = c[i].required_net_force + data.joint_transform[i] * at_a;
        downstream = data.force_at_base[i];
    }
}

}  // namespace vdc
