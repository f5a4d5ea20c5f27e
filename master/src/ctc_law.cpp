#include <algorithm>

#include "vdcbus/master/baseline_laws.hpp"

namespace vdc::master {
namespace {
KDL::Frame to_kdl(const Mat3& R, const Vec3& p) {
    return KDL::Frame(KDL::Rotation(R(0, 0), R(0, 1), R(0, 2), R(1, 0), R(1, 1), R(1, 2), R(2, 0), R(2, 1), R(2, 2)),
                      KDL::Vector(p.x(), p.y(), p.z()));
}
KDL::RigidBodyInertia to_kdl(const RigidBody& b) {
    const Mat3& I = b.inertia;
    return KDL::RigidBodyInertia(b.mass, KDL::Vector(b.com.x(), b.com.y(), b.com.z()),
                                 KDL::RotationalInertia(I(0, 0), I(1, 1), I(2, 2), I(0, 1), I(0, 2), I(1, 2)));
}
}  // namespace

KDL::Chain kdl_chain_of(std::span<const ModuleDescriptor> modules, const Pose& base_mount) {
    KDL::Chain chain;
    for (std::size_t k = 0; k < modules.size(); ++k) {
        const auto& m = modules[k];
        const KDL::Frame to_b = k == 0 ? to_kdl(base_mount.R, base_mount.p) : to_kdl(m.mount_R, Vec3::Zero());
        chain.addSegment(KDL::Segment(KDL::Joint(KDL::Joint::None), to_b, to_kdl(m.proximal_link)));
        chain.addSegment(KDL::Segment(KDL::Joint(KDL::Joint::None), to_kdl(m.joint_frame.R, m.joint_frame.p)));
        chain.addSegment(
            KDL::Segment(KDL::Joint(KDL::Joint::RotZ), to_kdl(m.tip_frame.R, m.tip_frame.p), to_kdl(m.distal_link)));
    }
    return chain;
}

CtcLaw::CtcLaw(const CtcGains& g, std::span<const ModuleDescriptor> modules, const Pose& base_mount,
               const Vec3& gravity)
    : g_(g), chain_(kdl_chain_of(modules, base_mount)) {
    for (const auto& m : modules) {
        drive_.push_back(m.drive);
        torque_limit_.push_back(m.limits.torque);
    }
    solver_ = std::make_unique<KDL::ChainIdSolver_RNE>(chain_, KDL::Vector(gravity.x(), gravity.y(), gravity.z()));
    const unsigned n = chain_.getNrOfJoints();
    q_.resize(n);
    qd_.resize(n);
    qdd_.resize(n);
    tau_.resize(n);
    f_ext_.assign(chain_.getNrOfSegments(), KDL::Wrench::Zero());
}

void CtcLaw::compute(std::span<const double> q, std::span<const double> qd, std::span<const JointSetpoint> desired,
                     std::span<double> tau) noexcept {
    const std::size_t n = drive_.size();
    for (std::size_t k = 0; k < n; ++k) {
        q_(k) = q[k];
        qd_(k) = qd[k];
        qdd_(k) = desired[k].acceleration + g_.kd * (desired[k].velocity - qd[k]) + g_.kp * (desired[k].position - q[k]);
    }
    // M a + C q̇ + G (KDL RNE; its work arrays are members sized at construction).
    solver_->CartToJnt(q_, qd_, qdd_, f_ext_, tau_);
    for (std::size_t k = 0; k < n; ++k) {
        const Drive& d = drive_[k];
        const double sgn = (qd[k] > 0) - (qd[k] < 0);
        const double t = tau_(k) + d.rotor_inertia * qdd_(k) + d.coulomb * sgn + d.viscous * qd[k] + d.offset;
        tau[k] = std::clamp(t, -torque_limit_[k], torque_limit_[k]);  // what the module would clamp it to
    }
}

}  // namespace vdc::master
