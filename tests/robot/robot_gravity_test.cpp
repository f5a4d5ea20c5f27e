// The shipped robots can hold themselves: at q = 0 the static gravity torque of every joint,
// from KDL's recursive Newton-Euler on a chain built from the robot file, is within the
// joint's torque limit. Also checks that the files' frames give the intended axis layout.
#include <gtest/gtest.h>

#include <kdl/chain.hpp>
#include <kdl/chainidsolver_recursive_newton_euler.hpp>
#include <kdl/frames.hpp>
#include <cmath>
#include <iostream>
#include <random>

#include "vdcbus/robot/robot_file.hpp"

namespace {

const std::string kSource = VDCBUS_SOURCE_DIR;

KDL::Frame to_kdl(const vdc::Mat3& R, const vdc::Vec3& p) {
    return {KDL::Rotation(R(0, 0), R(0, 1), R(0, 2), R(1, 0), R(1, 1), R(1, 2), R(2, 0), R(2, 1), R(2, 2)),
            KDL::Vector(p.x(), p.y(), p.z())};
}

KDL::RigidBodyInertia to_kdl(const vdc::RigidBody& b) {
    const vdc::Mat3& I = b.inertia;
    return KDL::RigidBodyInertia(b.mass, KDL::Vector(b.com.x(), b.com.y(), b.com.z()),
            KDL::RotationalInertia(I(0, 0), I(1, 1), I(2, 2), I(0, 1), I(0, 2), I(1, 2)));
}

// Per module (docs/vdc-math.md, exactness test): a fixed segment ending in B_k that carries the
// proximal link (KDL keeps a segment's inertia in its tip frame), a fixed segment B_k → A_k,
// then a RotZ segment ending in T_k that carries the distal link.
KDL::Chain chain_of(const vdc::RobotDescription& r) {
    KDL::Chain c;
    for (std::size_t k = 0; k < r.modules.size(); ++k) {
        const auto& m = r.modules[k];
        const KDL::Frame mount = k == 0 ? to_kdl(r.base_mount.R, r.base_mount.p)
                                        : to_kdl(m.mount_R, vdc::Vec3::Zero());
        c.addSegment(KDL::Segment(KDL::Joint(KDL::Joint::None), mount, to_kdl(m.proximal_link)));
        c.addSegment(KDL::Segment(KDL::Joint(KDL::Joint::None), to_kdl(m.joint_frame.R, m.joint_frame.p)));
        c.addSegment(KDL::Segment(KDL::Joint(KDL::Joint::RotZ), to_kdl(m.tip_frame.R, m.tip_frame.p),
                                  to_kdl(m.distal_link)));
    }
    return c;
}

KDL::JntArray gravity_torque(const vdc::RobotDescription& r, const KDL::JntArray& q) {
    const KDL::Chain c = chain_of(r);
    KDL::ChainIdSolver_RNE rne(c, KDL::Vector(r.gravity.x(), r.gravity.y(), r.gravity.z()));
    const unsigned n = c.getNrOfJoints();
    KDL::JntArray zero(n), tau(n);
    KDL::Wrenches f(c.getNrOfSegments(), KDL::Wrench::Zero());
    EXPECT_GE(rne.CartToJnt(q, zero, zero, f, tau), 0);
    return tau;
}

// Largest |τ_k| / limit_k over joints.
double worst_ratio(const vdc::RobotDescription& r, const KDL::JntArray& tau, std::size_t* at) {
    double worst = 0.0;
    for (std::size_t k = 0; k < r.modules.size(); ++k) {
        const double ratio = std::abs(tau(k)) / r.modules[k].limits.torque;
        if (ratio > worst) { worst = ratio; *at = k; }
    }
    return worst;
}

void check_holds_at_zero(const std::string& file) {
    const auto r = vdc::load_robot_file(kSource + file);
    const KDL::JntArray q(static_cast<unsigned>(r.modules.size()));
    const KDL::JntArray tau = gravity_torque(r, q);
    std::size_t at = 0;
    const double worst = worst_ratio(r, tau, &at);
    std::cout << file << ": q = 0, max |tau| = " << std::abs(tau(at)) << " N·m at " << r.modules[at].name
              << " (" << 100.0 * worst << "% of limit)\n";
    EXPECT_LT(worst, 1.0);
    // A deflection study for the comments of the robot files (sampled, not a bound).
    std::mt19937 rng(3);
    for (double amp : {0.05, 0.1, 0.3}) {
        std::uniform_real_distribution<double> u(-amp, amp);
        double sampled = 0.0;
        for (int s = 0; s < 2000; ++s) {
            KDL::JntArray qs(q.rows());
            for (unsigned i = 0; i < q.rows(); ++i) qs(i) = u(rng);
            std::size_t k = 0;
            sampled = std::max(sampled, worst_ratio(r, gravity_torque(r, qs), &k));
        }
        std::cout << file << ": |q_i| <= " << amp << " rad, 2000 samples, max |tau|/limit = " << sampled << "\n";
    }
}

TEST(RobotGravity, Demo6HoldsItselfAtZero) { check_holds_at_zero("/robots/demo6.yaml"); }
TEST(RobotGravity, Demo12HoldsItselfAtZero) { check_holds_at_zero("/robots/demo12.yaml"); }

TEST(RobotGravity, AxesAlternate) {
    // The intended layout: joint axes (A_k's z in the base frame, at q = 0) alternate between
    // vertical and horizontal, so the arms are spatial.
    for (const char* f : {"/robots/demo6.yaml", "/robots/demo12.yaml"}) {
        const auto r = vdc::load_robot_file(kSource + f);
        vdc::Pose B = r.base_mount;
        for (std::size_t k = 0; k < r.modules.size(); ++k) {
            const auto& m = r.modules[k];
            B.R = B.R * m.mount_R;
            const vdc::Pose A = B * m.joint_frame;
            const double vertical = std::abs(A.R.col(2).z());
            // Exact ±π/2 in double leaves ~1e-16 in the "zero" entries.
            EXPECT_NEAR(vertical, k % 2 == 0 ? 1.0 : 0.0, 1e-12) << f << " module " << k;
            B = A * m.tip_frame;
        }
    }
}

}  // namespace
