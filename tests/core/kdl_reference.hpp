// KDL's recursive Newton-Euler on the same chain: the independent reference. Each module is
// a fixed segment (to B_k, carrying the proximal link, inertia in its tip frame B_k), a fixed
// massless segment to A_k at q = 0, and a RotZ segment whose tip frame is T_k (distal link).
#pragma once
#include <vector>

#include <kdl/chain.hpp>
#include <kdl/chainidsolver_recursive_newton_euler.hpp>
#include <kdl/jntarray.hpp>

#include "vdcbus/core/module_descriptor.hpp"

namespace vdc::test {

inline KDL::Frame to_kdl(const Mat3& R, const Vec3& p) {
    return KDL::Frame(KDL::Rotation(R(0, 0), R(0, 1), R(0, 2), R(1, 0), R(1, 1), R(1, 2), R(2, 0), R(2, 1), R(2, 2)),
                      KDL::Vector(p.x(), p.y(), p.z()));
}

inline KDL::RigidBodyInertia to_kdl(const RigidBody& b) {
    const Mat3& I = b.inertia;
    return KDL::RigidBodyInertia(b.mass, KDL::Vector(b.com.x(), b.com.y(), b.com.z()),
                                 KDL::RotationalInertia(I(0, 0), I(1, 1), I(2, 2), I(0, 1), I(0, 2), I(1, 2)));
}

inline KDL::Chain kdl_chain(const std::vector<ModuleDescriptor>& modules, const Pose& base_mount) {
    KDL::Chain chain;
    for (std::size_t k = 0; k < modules.size(); ++k) {
        const auto& m = modules[k];
        const KDL::Frame to_b = k == 0 ? to_kdl(base_mount.R, base_mount.p) : to_kdl(m.mount_R, Vec3::Zero());
        chain.addSegment(KDL::Segment(KDL::Joint(KDL::Joint::None), to_b, to_kdl(m.proximal_link)));
        chain.addSegment(KDL::Segment(KDL::Joint(KDL::Joint::None), to_kdl(m.joint_frame.R, m.joint_frame.p)));
        chain.addSegment(KDL::Segment(KDL::Joint(KDL::Joint::RotZ), to_kdl(m.tip_frame.R, m.tip_frame.p), to_kdl(m.distal_link)));
    }
    return chain;
}

// τ = RNE(q, q̇, q̈) + I_m q̈ + k_c sign(q̇) + k_v q̇ + c (docs/vdc-math.md, "How it is checked").
inline std::vector<double> reference_torques(const std::vector<ModuleDescriptor>& modules, const Pose& base_mount,
                                             const Vec3& gravity, const std::vector<double>& q,
                                             const std::vector<double>& qd, const std::vector<double>& qdd) {
    const KDL::Chain chain = kdl_chain(modules, base_mount);
    const unsigned n = chain.getNrOfJoints();
    KDL::JntArray jq(n), jqd(n), jqdd(n), tau(n);
    for (unsigned i = 0; i < n; ++i) {
        jq(i) = q[i];
        jqd(i) = qd[i];
        jqdd(i) = qdd[i];
    }
    KDL::ChainIdSolver_RNE solver(chain, KDL::Vector(gravity.x(), gravity.y(), gravity.z()));
    KDL::Wrenches f_ext(chain.getNrOfSegments(), KDL::Wrench::Zero());
    solver.CartToJnt(jq, jqd, jqdd, f_ext, tau);
    std::vector<double> out(n);
    for (unsigned i = 0; i < n; ++i) {
        const Drive& d = modules[i].drive;
        const double sgn = (qd[i] > 0) - (qd[i] < 0);
        out[i] = tau(i) + d.rotor_inertia * qdd[i] + d.coulomb * sgn + d.viscous * qd[i] + d.offset;
    }
    return out;
}

}  // namespace vdc::test
