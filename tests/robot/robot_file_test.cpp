// Loading the shipped robots, the rpy convention, and the exact write → read round trips.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <random>
#include <stdexcept>

#include "vdcbus/robot/robot_file.hpp"

namespace {

const std::string kSource = VDCBUS_SOURCE_DIR;

// Bitwise equality of every field (the round trip must be exact, not merely close).
void expect_same(const vdc::ModuleDescriptor& a, const vdc::ModuleDescriptor& b) {
    EXPECT_EQ(a.name, b.name);
    EXPECT_TRUE(a.mount_R == b.mount_R);
    EXPECT_TRUE(a.joint_frame.R == b.joint_frame.R);
    EXPECT_TRUE(a.joint_frame.p == b.joint_frame.p);
    EXPECT_TRUE(a.tip_frame.R == b.tip_frame.R);
    EXPECT_TRUE(a.tip_frame.p == b.tip_frame.p);
    for (auto [x, y] : {std::pair{&a.proximal_link, &b.proximal_link},
                        std::pair{&a.distal_link, &b.distal_link}}) {
        EXPECT_EQ(x->mass, y->mass);
        EXPECT_TRUE(x->com == y->com);
        EXPECT_TRUE(x->inertia == y->inertia);
    }
    EXPECT_EQ(a.drive.rotor_inertia, b.drive.rotor_inertia);
    EXPECT_EQ(a.drive.coulomb, b.drive.coulomb);
    EXPECT_EQ(a.drive.viscous, b.drive.viscous);
    EXPECT_EQ(a.drive.offset, b.drive.offset);
    const vdc::DriveScaling &sa = a.drive.scaling, &sb = b.drive.scaling;
    EXPECT_EQ(sa.counts_per_revolution, sb.counts_per_revolution);
    EXPECT_EQ(sa.gear_ratio, sb.gear_ratio);
    EXPECT_EQ(sa.position_offset, sb.position_offset);
    EXPECT_EQ(std::signbit(sa.position_offset), std::signbit(sb.position_offset));
    EXPECT_EQ(sa.direction, sb.direction);
    EXPECT_EQ(sa.rated_torque, sb.rated_torque);
    EXPECT_EQ(a.limits.position_min, b.limits.position_min);
    EXPECT_EQ(a.limits.position_max, b.limits.position_max);
    EXPECT_EQ(a.limits.velocity, b.limits.velocity);
    EXPECT_EQ(a.limits.torque, b.limits.torque);
}

TEST(RobotFile, LoadsDemo6) {
    const auto r = vdc::load_robot_file(kSource + "/robots/demo6.yaml");
    EXPECT_EQ(r.name, "demo6");
    ASSERT_EQ(r.modules.size(), 6u);
    EXPECT_EQ(r.gravity, vdc::Vec3(0, 0, -9.81));
    for (const auto& m : r.modules) {
        // Paper's module: about 2.6 kg, 11 N·m peak.
        EXPECT_NEAR(m.proximal_link.mass + m.distal_link.mass, 2.6, 1e-12);
        EXPECT_EQ(m.limits.torque, 11.0);
        EXPECT_GT(m.drive.rotor_inertia, 0.0);
    }
    EXPECT_EQ(r.modules[0].name, "m1");
    EXPECT_EQ(r.modules[5].name, "m6");
    // The inertia entries map to the tensor as URDF's: I(0,1) = ixy, I(0,2) = ixz, I(1,2) = iyz.
    const vdc::Mat3& I = r.modules[0].proximal_link.inertia;
    EXPECT_EQ(I(0, 0), 0.00102);
    EXPECT_EQ(I(0, 1), 0.00001);
    EXPECT_EQ(I(1, 0), 0.00001);
    EXPECT_EQ(I(0, 2), -0.00002);
    EXPECT_EQ(I(1, 2), 0.000015);
    EXPECT_EQ(I(2, 1), 0.000015);
    EXPECT_EQ(r.control.lambda, 20.0);
    EXPECT_EQ(r.protocol.ethertype, 0x88B5);
    EXPECT_EQ(r.source_file, kSource + "/robots/demo6.yaml");
}

TEST(RobotFile, LoadsDemo12) {
    const auto r = vdc::load_robot_file(kSource + "/robots/demo12.yaml");
    EXPECT_EQ(r.name, "demo12");
    ASSERT_EQ(r.modules.size(), 12u);
    EXPECT_EQ(r.base_mount.p, vdc::Vec3(0, 0, 0.5));
    for (const auto& m : r.modules) EXPECT_NEAR(m.proximal_link.mass + m.distal_link.mass, 2.6, 1e-12);
}

TEST(Rpy, MatchesHandComputedRotations) {
    // roll = π/2 alone: Rx(π/2) maps y to z and z to -y.
    const double h = M_PI / 2;
    vdc::Mat3 rx;
    rx << 1, 0, 0, 0, 0, -1, 0, 1, 0;
    // 1e-15: cos(π/2) in double is 6.1e-17, so the exact zeros come out as ~1e-16.
    EXPECT_LT((vdc::rpy_to_matrix({h, 0, 0}) - rx).cwiseAbs().maxCoeff(), 1e-15);
    // pitch = π/2, yaw = π/2: Rz(π/2)·Ry(π/2) = [[0,-1,0],[0,0,1],[-1,0,0]]; the other order
    // Ry·Rz would give [[0,0,1],[1,0,0],[0,1,0]], so this pins the URDF order.
    vdc::Mat3 zy;
    zy << 0, -1, 0, 0, 0, 1, -1, 0, 0;
    EXPECT_LT((vdc::rpy_to_matrix({0, h, h}) - zy).cwiseAbs().maxCoeff(), 1e-15);
    // A generic triple against the product of elementary rotations (round-off ~1e-16).
    const vdc::Vec3 rpy(0.3, -0.7, 1.9);
    const vdc::Mat3 ref = (Eigen::AngleAxisd(rpy.z(), vdc::Vec3::UnitZ()) *
                           Eigen::AngleAxisd(rpy.y(), vdc::Vec3::UnitY()) *
                           Eigen::AngleAxisd(rpy.x(), vdc::Vec3::UnitX())).toRotationMatrix();
    EXPECT_LT((vdc::rpy_to_matrix(rpy) - ref).cwiseAbs().maxCoeff(), 1e-15);
}

TEST(Rpy, MatrixToRpyInvertsOnRandomAngles) {
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> u(-3.1, 3.1), p(-1.5, 1.5);
    for (int i = 0; i < 1000; ++i) {
        const vdc::Vec3 a(u(rng), p(rng), u(rng));
        const vdc::Vec3 b = vdc::matrix_to_rpy(vdc::rpy_to_matrix(a));
        // Away from gimbal lock (|pitch| ≤ 1.5) the inverse is well conditioned: ~1e-14.
        EXPECT_LT((a - b).cwiseAbs().maxCoeff(), 1e-12) << a.transpose();
    }
    // Gimbal lock: only roll - yaw is defined, the matrix must still be reproduced.
    const vdc::Mat3 R = vdc::rpy_to_matrix({0.4, M_PI / 2, -0.3});
    EXPECT_LT((vdc::rpy_to_matrix(vdc::matrix_to_rpy(R)) - R).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(RoundTrip, ModuleYamlIsExactForShippedModules) {
    for (const char* f : {"/robots/demo6.yaml", "/robots/demo12.yaml"}) {
        const auto r = vdc::load_robot_file(kSource + f);
        for (const auto& m : r.modules) {
            const std::string text = vdc::module_to_yaml(m);
            expect_same(m, vdc::parse_module_yaml(text, "descriptor"));
            // And the text itself is a fixed point.
            EXPECT_EQ(vdc::module_to_yaml(vdc::parse_module_yaml(text, "descriptor")), text);
        }
    }
}

TEST(RoundTrip, ModuleYamlIsExactForRandomValues) {
    std::mt19937 rng(11);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    for (int i = 0; i < 200; ++i) {
        vdc::ModuleDescriptor m;
        m.name = "r" + std::to_string(i);
        m.mount_rpy = {u(rng) * 3, u(rng) * 1.5, u(rng) * 3};
        m.mount_R = vdc::rpy_to_matrix(m.mount_rpy);
        m.joint_rpy = {u(rng), u(rng), u(rng)};
        m.joint_frame = {vdc::rpy_to_matrix(m.joint_rpy), {u(rng), u(rng), u(rng)}};
        m.tip_rpy = {u(rng), u(rng), u(rng)};
        m.tip_frame = {vdc::rpy_to_matrix(m.tip_rpy), {u(rng), u(rng), u(rng)}};
        for (vdc::RigidBody* b : {&m.proximal_link, &m.distal_link}) {
            b->mass = 1.0 + u(rng) * 0.5;
            b->com = {u(rng), u(rng), u(rng)};
            // Diagonally dominant → positive definite and within the triangle inequality.
            const double off = 0.001 * u(rng);
            b->inertia << 0.01 + 0.001 * u(rng), off, -off, off, 0.01 + 0.001 * u(rng), 0.5 * off,
                -off, 0.5 * off, 0.01 + 0.001 * u(rng);
        }
        m.drive.rotor_inertia = std::abs(u(rng));
        m.drive.coulomb = std::abs(u(rng));
        m.drive.viscous = std::abs(u(rng));
        m.drive.offset = u(rng);
        if (i % 2 == 1) {  // every other module with a drive scaling, its "not given" zeros now and then
            vdc::DriveScaling& sc = m.drive.scaling;
            sc.counts_per_revolution = i % 6 == 1 ? 0.0 : std::floor(1 + std::abs(u(rng)) * 1e7);
            sc.gear_ratio = 1 + std::abs(u(rng)) * 160;
            sc.position_offset = u(rng) * 3;
            sc.direction = u(rng) < 0 ? -1 : 1;
            sc.rated_torque = i % 10 == 3 ? 0.0 : std::abs(u(rng)) + 0.01;
        }
        m.limits = {-3.0 + u(rng) * 0.1, 3.0 + u(rng) * 0.1, 1.0 + std::abs(u(rng)), 5.0 + std::abs(u(rng))};
        expect_same(m, vdc::parse_module_yaml(vdc::module_to_yaml(m), "descriptor"));
    }
}

TEST(RoundTrip, DriveScalingIsWrittenOnlyWhenGiven) {
    // A module without a scaling has the descriptor text it had before the key existed, so its
    // hash (DISCOVERY_REPLY) does not change; one with a scaling carries it exactly.
    vdc::ModuleDescriptor m = vdc::load_robot_file(kSource + "/robots/demo6.yaml").modules[2];
    const std::string plain = vdc::module_to_yaml(m);
    EXPECT_EQ(plain.find("scaling"), std::string::npos) << plain;
    EXPECT_NE(plain.find("drive: {rotor_inertia: "), std::string::npos) << plain;
    m.drive.scaling = {131072, 100, -0.125, -1, 1.27};
    const std::string text = vdc::module_to_yaml(m);
    EXPECT_NE(text.find("scaling: {counts_per_revolution: 131072, gear_ratio: 100, position_offset: -0.125, "
                        "direction: -1, rated_torque: 1.27}}"),
              std::string::npos)
        << text;
    expect_same(m, vdc::parse_module_yaml(text, "descriptor"));
    // The "not given" zeros are left out (the reader refuses an explicit 0).
    m.drive.scaling = {0, 50, 0, 1, 0};
    const std::string partial = vdc::module_to_yaml(m);
    EXPECT_NE(partial.find("scaling: {gear_ratio: 50, position_offset: 0, direction: 1}}"), std::string::npos)
        << partial;
    expect_same(m, vdc::parse_module_yaml(partial, "descriptor"));
    // -0.0 alone differs from the default only in its sign bit, and survives too.
    m.drive.scaling = {};
    m.drive.scaling.position_offset = -0.0;
    expect_same(m, vdc::parse_module_yaml(vdc::module_to_yaml(m), "descriptor"));
}

TEST(RoundTrip, ModuleBuiltFromMatricesIsClose) {
    // A descriptor built in code without rpy angles: written from matrix_to_rpy, so close to
    // round-off (a few 1e-16 per entry), not bit-exact.
    vdc::ModuleDescriptor m = vdc::load_robot_file(kSource + "/robots/demo6.yaml").modules[1];
    m.mount_R = Eigen::AngleAxisd(0.8, vdc::Vec3(1, 2, 3).normalized()).toRotationMatrix();
    const auto back = vdc::parse_module_yaml(vdc::module_to_yaml(m), "descriptor");
    EXPECT_LT((back.mount_R - m.mount_R).cwiseAbs().maxCoeff(), 1e-14);
}

TEST(RoundTrip, RobotYamlIsExact) {
    auto r = vdc::load_robot_file(kSource + "/robots/demo12.yaml");
    r.protocol.profile = vdc::proto::Profile::full32;
    r.protocol.ethertype = 0x0600;
    r.protocol.scales.force = 123.25;
    r.control.adaptation = true;
    r.control.bound_fraction = 0.1;
    r.control.lambda = 1.0 / 3.0;
    r.base_mount_rpy = {0.1, 0.2, 0.3};
    r.base_mount.R = vdc::rpy_to_matrix(r.base_mount_rpy);
    r.gravity = {0.1, -0.2, -9.80665};
    r.modules[4].drive.scaling = {524288, 121, 0.5 / 3.0, -1, 0.64};
    const std::string text = vdc::robot_to_yaml(r);
    const auto back = vdc::parse_robot_yaml(text, "written");
    EXPECT_EQ(back.name, r.name);
    EXPECT_TRUE(back.gravity == r.gravity);
    EXPECT_TRUE(back.base_mount.R == r.base_mount.R);
    EXPECT_TRUE(back.base_mount.p == r.base_mount.p);
    ASSERT_EQ(back.modules.size(), r.modules.size());
    for (std::size_t i = 0; i < r.modules.size(); ++i) expect_same(r.modules[i], back.modules[i]);
    EXPECT_EQ(back.protocol.profile, vdc::proto::Profile::full32);
    EXPECT_EQ(back.protocol.ethertype, 0x0600);
    EXPECT_EQ(back.protocol.scales.force, 123.25);
    EXPECT_EQ(back.protocol.scales.position, r.protocol.scales.position);
    EXPECT_TRUE(back.control.adaptation);
    EXPECT_EQ(back.control.bound_fraction, 0.1);
    EXPECT_EQ(back.control.lambda, 1.0 / 3.0);
    EXPECT_EQ(vdc::robot_to_yaml(back), text);
}

TEST(RoundTrip, RobotYamlRejectsRotatedFirstModule) {
    auto r = vdc::load_robot_file(kSource + "/robots/demo6.yaml");
    r.modules[0].mount_R = vdc::rpy_to_matrix({0.1, 0, 0});
    EXPECT_THROW(vdc::robot_to_yaml(r), std::invalid_argument);
}

TEST(Replicate, CopiesTheFirstModule) {
    const auto r = vdc::load_robot_file(kSource + "/robots/demo6.yaml");
    const auto big = vdc::replicate_module(r, 9);
    ASSERT_EQ(big.modules.size(), 9u);
    for (std::size_t i = 0; i < 9; ++i) {
        EXPECT_EQ(big.modules[i].name, "m" + std::to_string(i + 1));
        vdc::ModuleDescriptor expected = r.modules[0];
        expected.name = big.modules[i].name;
        expect_same(expected, big.modules[i]);
    }
    EXPECT_TRUE(big.gravity == r.gravity);
    EXPECT_THROW(vdc::replicate_module(r, 0), std::invalid_argument);
    EXPECT_THROW(vdc::replicate_module(vdc::RobotDescription{}, 3), std::invalid_argument);
    // The result is a valid robot file again.
    EXPECT_EQ(vdc::parse_robot_yaml(vdc::robot_to_yaml(big), "x").modules.size(), 9u);
}

}  // namespace
