#include "vdcbus/master/descriptor_compare.hpp"

#include <cstdio>

namespace vdc::master {
namespace {

struct Cmp {
    std::optional<std::string> diff;
    void value(const std::string& key, double a, double b) {
        if (diff || a == b) return;
        char buf[96];
        std::snprintf(buf, sizeof buf, " (module %.17g, file %.17g)", a, b);
        diff = key + buf;
    }
    void vec(const std::string& key, const Vec3& a, const Vec3& b) {
        for (int i = 0; i < 3; ++i) value(key + "[" + std::to_string(i) + "]", a(i), b(i));
    }
    void mat(const std::string& key, const Mat3& a, const Mat3& b) {
        for (int i = 0; i < 3; ++i)
            for (int j = 0; j < 3; ++j) value(key + "(" + std::to_string(i) + "," + std::to_string(j) + ")", a(i, j), b(i, j));
    }
    void body(const std::string& key, const RigidBody& a, const RigidBody& b) {
        value(key + ".mass", a.mass, b.mass);
        vec(key + ".com", a.com, b.com);
        static const char* names[3][3] = {{"ixx", "ixy", "ixz"}, {"ixy", "iyy", "iyz"}, {"ixz", "iyz", "izz"}};
        for (int i = 0; i < 3; ++i)
            for (int j = i; j < 3; ++j) value(key + ".inertia." + names[i][j], a.inertia(i, j), b.inertia(i, j));
    }
};

}  // namespace

std::optional<std::string> first_difference(const ModuleDescriptor& m, const ModuleDescriptor& f) {
    if (m.name != f.name) return "name (module '" + m.name + "', file '" + f.name + "')";
    Cmp c;
    c.vec("mount_rpy", m.mount_rpy, f.mount_rpy);
    c.mat("mount_rpy (rotation)", m.mount_R, f.mount_R);
    c.vec("joint_frame.xyz", m.joint_frame.p, f.joint_frame.p);
    c.vec("joint_frame.rpy", m.joint_rpy, f.joint_rpy);
    c.mat("joint_frame.rpy (rotation)", m.joint_frame.R, f.joint_frame.R);
    c.vec("tip_frame.xyz", m.tip_frame.p, f.tip_frame.p);
    c.vec("tip_frame.rpy", m.tip_rpy, f.tip_rpy);
    c.mat("tip_frame.rpy (rotation)", m.tip_frame.R, f.tip_frame.R);
    c.body("proximal_link", m.proximal_link, f.proximal_link);
    c.body("distal_link", m.distal_link, f.distal_link);
    c.value("drive.rotor_inertia", m.drive.rotor_inertia, f.drive.rotor_inertia);
    c.value("drive.coulomb", m.drive.coulomb, f.drive.coulomb);
    c.value("drive.viscous", m.drive.viscous, f.drive.viscous);
    c.value("drive.offset", m.drive.offset, f.drive.offset);
    c.value("limits.position[0]", m.limits.position_min, f.limits.position_min);
    c.value("limits.position[1]", m.limits.position_max, f.limits.position_max);
    c.value("limits.velocity", m.limits.velocity, f.limits.velocity);
    c.value("limits.torque", m.limits.torque, f.limits.torque);
    return c.diff;
}

}  // namespace vdc::master
