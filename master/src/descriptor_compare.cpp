#include "vdcbus/master/descriptor_compare.hpp"

#include <charconv>

namespace vdc::master {
namespace {

// The shortest text that reads back as the same double: exact, and 0.1 stays "0.1".
std::string number(double v) {
    char buf[32];
    const auto r = std::to_chars(buf, buf + sizeof buf, v);
    return std::string(buf, r.ptr);
}

struct Cmp {
    std::vector<FieldDifference> out;
    FieldGroup group = FieldGroup::kinematics;
    void value(const std::string& key, double a, double b) {
        if (a != b) out.push_back({key, group, number(a), number(b)});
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

const char* to_string(FieldGroup g) {
    switch (g) {
        case FieldGroup::name: return "name";
        case FieldGroup::kinematics: return "kinematics";
        case FieldGroup::dynamics: return "dynamics";
        case FieldGroup::limits: return "limits";
    }
    return "?";
}

std::vector<FieldDifference> differences(const ModuleDescriptor& m, const ModuleDescriptor& f) {
    Cmp c;
    if (m.name != f.name) c.out.push_back({"name", FieldGroup::name, m.name, f.name});
    c.group = FieldGroup::kinematics;
    c.vec("mount_rpy", m.mount_rpy, f.mount_rpy);
    c.mat("mount_rpy (rotation)", m.mount_R, f.mount_R);
    c.vec("joint_frame.xyz", m.joint_frame.p, f.joint_frame.p);
    c.vec("joint_frame.rpy", m.joint_rpy, f.joint_rpy);
    c.mat("joint_frame.rpy (rotation)", m.joint_frame.R, f.joint_frame.R);
    c.vec("tip_frame.xyz", m.tip_frame.p, f.tip_frame.p);
    c.vec("tip_frame.rpy", m.tip_rpy, f.tip_rpy);
    c.mat("tip_frame.rpy (rotation)", m.tip_frame.R, f.tip_frame.R);
    c.group = FieldGroup::dynamics;
    c.body("proximal_link", m.proximal_link, f.proximal_link);
    c.body("distal_link", m.distal_link, f.distal_link);
    c.value("drive.rotor_inertia", m.drive.rotor_inertia, f.drive.rotor_inertia);
    c.value("drive.coulomb", m.drive.coulomb, f.drive.coulomb);
    c.value("drive.viscous", m.drive.viscous, f.drive.viscous);
    c.value("drive.offset", m.drive.offset, f.drive.offset);
    c.group = FieldGroup::limits;
    c.value("limits.position[0]", m.limits.position_min, f.limits.position_min);
    c.value("limits.position[1]", m.limits.position_max, f.limits.position_max);
    c.value("limits.velocity", m.limits.velocity, f.limits.velocity);
    c.value("limits.torque", m.limits.torque, f.limits.torque);
    c.value("limits.following_error", m.limits.following_error, f.limits.following_error);
    return std::move(c.out);
}

std::optional<std::string> first_difference(const ModuleDescriptor& m, const ModuleDescriptor& f) {
    const auto d = differences(m, f);
    if (d.empty()) return std::nullopt;
    const auto& x = d.front();
    if (x.group == FieldGroup::name) return "name (module '" + x.a + "', file '" + x.b + "')";
    return x.key + " (module " + x.a + ", file " + x.b + ")";
}

}  // namespace vdc::master
