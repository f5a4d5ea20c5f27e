// Random modular arms and their KDL reference chains for the virtual-arm tests.
#pragma once
#include <Eigen/Geometry>
#include <kdl/chain.hpp>
#include <kdl/frames.hpp>
#include <kdl/rigidbodyinertia.hpp>
#include <kdl/rotationalinertia.hpp>
#include <kdl/segment.hpp>
#include <random>

#include "vdcbus/robot/robot_description.hpp"

namespace simtest {

inline vdc::Mat3 random_rotation(std::mt19937_64& rng) {
    std::uniform_real_distribution<double> a(-3.14159, 3.14159);
    return (Eigen::AngleAxisd(a(rng), vdc::Vec3::UnitZ()) * Eigen::AngleAxisd(a(rng), vdc::Vec3::UnitY()) *
            Eigen::AngleAxisd(a(rng), vdc::Vec3::UnitX()))
        .toRotationMatrix();
}

inline vdc::Vec3 random_vec(std::mt19937_64& rng, double scale) {
    std::uniform_real_distribution<double> u(-scale, scale);
    return {u(rng), u(rng), u(rng)};
}

// Principal moments that satisfy the triangle inequality, turned by a random rotation: a valid
// inertia with products of inertia in every entry.
inline vdc::RigidBody random_body(std::mt19937_64& rng) {
    std::uniform_real_distribution<double> mass(0.3, 3.0), moment(0.002, 0.02);
    vdc::RigidBody b;
    b.mass = mass(rng);
    b.com = random_vec(rng, 0.08);
    vdc::Vec3 m(moment(rng), moment(rng), moment(rng));
    int i = 0;
    m.maxCoeff(&i);
    m[i] = std::min(m[i], 0.9 * (m.sum() - m[i]));  // strictly inside the triangle inequality
    const vdc::Mat3 R = random_rotation(rng);
    const vdc::Mat3 I = R * m.asDiagonal() * R.transpose();
    b.inertia = 0.5 * (I + I.transpose());
    return b;
}

// with_friction: nonzero Coulomb friction (the inverse-dynamics comparison handles it
// analytically; the free-fall energy test needs it zero).
inline vdc::RobotDescription random_robot(int n, std::uint64_t seed, bool with_friction = true) {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> u01(0.0, 1.0);
    vdc::RobotDescription r;
    r.name = "random" + std::to_string(seed);
    r.gravity = vdc::Vec3(0.3, -0.2, -9.81);
    r.base_mount = {random_rotation(rng), random_vec(rng, 0.2)};
    for (int k = 0; k < n; ++k) {
        vdc::ModuleDescriptor m;
        m.name = "m" + std::to_string(k + 1);
        m.mount_R = k == 0 ? vdc::Mat3::Identity() : random_rotation(rng);
        m.joint_frame = {random_rotation(rng), random_vec(rng, 0.1)};
        m.tip_frame = {random_rotation(rng), random_vec(rng, 0.15)};
        m.proximal_link = random_body(rng);
        m.distal_link = random_body(rng);
        m.drive.rotor_inertia = 0.01 + 0.1 * u01(rng);
        m.drive.coulomb = with_friction ? 0.1 + 0.5 * u01(rng) : 0.0;
        m.drive.viscous = with_friction ? 0.1 + u01(rng) : 0.0;
        m.drive.offset = with_friction ? 0.05 * (u01(rng) - 0.5) : 0.0;
        m.limits = {-3.0, 3.0, 5.0, 1000.0};
        r.modules.push_back(m);
    }
    return r;
}

inline KDL::Frame to_kdl(const vdc::Pose& p) {
    const auto& R = p.R;
    return KDL::Frame(KDL::Rotation(R(0, 0), R(0, 1), R(0, 2), R(1, 0), R(1, 1), R(1, 2), R(2, 0), R(2, 1), R(2, 2)),
                      KDL::Vector(p.p[0], p.p[1], p.p[2]));
}

inline KDL::RigidBodyInertia to_kdl(const vdc::RigidBody& b) {
    const auto& I = b.inertia;
    return KDL::RigidBodyInertia(b.mass, KDL::Vector(b.com[0], b.com[1], b.com[2]),
                                 KDL::RotationalInertia(I(0, 0), I(1, 1), I(2, 2), I(0, 1), I(0, 2), I(1, 2)));
}

// Per module: a fixed segment to B_k carrying the proximal link (KDL keeps a segment's
// inertia in its tip frame), a fixed massless segment to A_k, and a RotZ segment to T_k
// carrying the distal link.
inline KDL::Chain kdl_chain(const vdc::RobotDescription& r) {
    KDL::Chain c;
    for (std::size_t k = 0; k < r.modules.size(); ++k) {
        const auto& m = r.modules[k];
        const vdc::Pose mount{m.mount_R, vdc::Vec3::Zero()};
        const vdc::Pose B = k == 0 ? r.base_mount * mount : mount;
        c.addSegment(KDL::Segment(KDL::Joint(KDL::Joint::None), to_kdl(B), to_kdl(m.proximal_link)));
        c.addSegment(KDL::Segment(KDL::Joint(KDL::Joint::None), to_kdl(m.joint_frame)));
        c.addSegment(KDL::Segment(KDL::Joint(KDL::Joint::RotZ), to_kdl(m.tip_frame), to_kdl(m.distal_link)));
    }
    return c;
}

inline KDL::Vector kdl_gravity(const vdc::RobotDescription& r) {
    return KDL::Vector(r.gravity[0], r.gravity[1], r.gravity[2]);
}

}  // namespace simtest
