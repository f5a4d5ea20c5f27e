// Random but physically valid module chains for property tests: frames rotated and offset
// in every direction, centres of mass off every axis, products of inertia, random gravity.
#pragma once
#include <random>
#include <vector>

#include <Eigen/Geometry>

#include "vdcbus/core/module_descriptor.hpp"
#include "vdcbus/core/spatial.hpp"

namespace vdc::test {

struct RandomChain {
    std::vector<ModuleDescriptor> modules;
    Vec3 gravity;
    Pose base_mount;
};

class RobotGenerator {
public:
    explicit RobotGenerator(unsigned seed) : rng_(seed) {}

    double uniform(double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(rng_); }
    Vec3 vec(double lo, double hi) { return Vec3(uniform(lo, hi), uniform(lo, hi), uniform(lo, hi)); }
    Vec6 vec6(double lo, double hi) {
        Vec6 v;
        for (int i = 0; i < 6; ++i) v(i) = uniform(lo, hi);
        return v;
    }
    Mat3 rotation() { return Eigen::Quaterniond(Eigen::Vector4d(vec6(-1, 1).head<4>())).normalized().toRotationMatrix(); }
    Pose pose(double reach) { return {rotation(), vec(-reach, reach)}; }

    RigidBody body() {
        RigidBody b;
        b.mass = uniform(0.2, 3.0);
        b.com = vec(-0.1, 0.1);
        // Principal moments that satisfy the triangle inequality with margin, then rotated
        // so every product of inertia is non-zero.
        const double base = uniform(0.005, 0.03);
        const Vec3 principal = Vec3::Constant(base) + vec(0.0, base * 0.9);
        const Mat3 q = rotation();
        b.inertia = q * principal.asDiagonal() * q.transpose();
        return b;
    }

    ModuleDescriptor module(bool first) {
        ModuleDescriptor m;
        m.name = "r";
        m.mount_R = first ? Mat3::Identity() : rotation();
        m.joint_frame = pose(0.1);
        m.tip_frame = pose(0.15);
        m.proximal_link = body();
        m.distal_link = body();
        // One by one, in the order the draws were always made (the chains stay the same).
        m.drive.rotor_inertia = uniform(0.01, 0.1);
        m.drive.coulomb = uniform(0.1, 0.5);
        m.drive.viscous = uniform(0.1, 1.0);
        m.drive.offset = uniform(-0.3, 0.3);
        m.limits = {-3.0, 3.0, 2.0, 11.0};
        return m;
    }

    RandomChain chain(std::size_t n) {
        RandomChain c;
        for (std::size_t k = 0; k < n; ++k) c.modules.push_back(module(k == 0));
        c.gravity = vec(-1, 1).normalized() * 9.81;
        c.base_mount = pose(0.2);
        return c;
    }

private:
    std::mt19937 rng_;
};

}  // namespace vdc::test
