// Robot-file writer: the canonical YAML of a module and of a robot. Doubles are printed with
// 17 significant digits, which a correctly rounded reader (std::from_chars) maps back to the
// same double, so write → read is exact.
#include <cmath>
#include <cstdio>
#include <sstream>
#include <stdexcept>
#include <string>

#include "vdcbus/robot/robot_file.hpp"

namespace vdc {

namespace {

std::string num(double v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.17g", v);
    return buf;
}

std::string list(const Vec3& v) { return "[" + num(v.x()) + ", " + num(v.y()) + ", " + num(v.z()) + "]"; }

// The file's angles when they still give R exactly (descriptor loaded from a file), otherwise
// angles derived from R (descriptor built in code).
Vec3 angles_for(const Mat3& R, const Vec3& recorded) {
    if (rpy_to_matrix(recorded) == R) return recorded;
    return matrix_to_rpy(R);
}

std::string frame(const Pose& pose, const Vec3& recorded_rpy) {
    return "{xyz: " + list(pose.p) + ", rpy: " + list(angles_for(pose.R, recorded_rpy)) + "}";
}

void link(std::ostringstream& out, const char* key, const RigidBody& b, const std::string& ind) {
    const Mat3& I = b.inertia;
    out << ind << key << ":\n"
        << ind << "  mass: " << num(b.mass) << "\n"
        << ind << "  com: " << list(b.com) << "\n"
        << ind << "  inertia: {ixx: " << num(I(0, 0)) << ", iyy: " << num(I(1, 1))
        << ", izz: " << num(I(2, 2)) << ", ixy: " << num(I(0, 1)) << ", ixz: " << num(I(0, 2))
        << ", iyz: " << num(I(1, 2)) << "}\n";
}

// Written only when something differs from DriveScaling's defaults, so the descriptor text
// (and its hash) of a module without a scaling is what it was before the key existed; within
// it the two "not given" zeros are left out, as the reader would refuse them.
std::string scaling(const DriveScaling& s) {
    const DriveScaling none;
    if (s.counts_per_revolution == none.counts_per_revolution && s.gear_ratio == none.gear_ratio &&
        s.position_offset == none.position_offset && !std::signbit(s.position_offset) &&
        s.direction == none.direction && s.rated_torque == none.rated_torque)
        return "";
    std::string out = ", scaling: {";
    if (s.counts_per_revolution != 0) out += "counts_per_revolution: " + num(s.counts_per_revolution) + ", ";
    out += "gear_ratio: " + num(s.gear_ratio) + ", position_offset: " + num(s.position_offset) +
           ", direction: " + std::to_string(s.direction);
    if (s.rated_torque != 0) out += ", rated_torque: " + num(s.rated_torque);
    return out + "}";
}

// ind: indentation of the entry's keys; first_prefix replaces ind on the first line ("- ").
void module_body(std::ostringstream& out, const ModuleDescriptor& m, const std::string& ind,
                 const std::string& first_prefix, bool with_mount) {
    out << first_prefix << "name: \"" << m.name << "\"\n";
    if (with_mount) out << ind << "mount_rpy: " << list(angles_for(m.mount_R, m.mount_rpy)) << "\n";
    out << ind << "joint_frame: " << frame(m.joint_frame, m.joint_rpy) << "\n";
    out << ind << "tip_frame: " << frame(m.tip_frame, m.tip_rpy) << "\n";
    link(out, "proximal_link", m.proximal_link, ind);
    link(out, "distal_link", m.distal_link, ind);
    const Drive& d = m.drive;
    out << ind << "drive: {rotor_inertia: " << num(d.rotor_inertia) << ", coulomb: " << num(d.coulomb)
        << ", viscous: " << num(d.viscous) << ", offset: " << num(d.offset) << scaling(d.scaling) << "}\n";
    const JointLimits& l = m.limits;
    out << ind << "limits: {position: [" << num(l.position_min) << ", " << num(l.position_max)
        << "], velocity: " << num(l.velocity) << ", torque: " << num(l.torque);
    // Written only when not the default, so a descriptor's text (and hash) is as before.
    if (l.following_error != kDefaultFollowingError) out << ", following_error: " << num(l.following_error);
    out << "}\n";
}

}  // namespace

std::string module_to_yaml(const ModuleDescriptor& module) {
    std::ostringstream out;
    module_body(out, module, "", "", true);
    return out.str();
}

std::string robot_to_yaml(const RobotDescription& robot) {
    if (!robot.modules.empty() && robot.modules[0].mount_R != Mat3::Identity()) {
        throw std::invalid_argument(
            "robot_to_yaml: modules[0].mount_R must be the identity (a robot file gives the first "
            "module's mounting as base_mount)");
    }
    std::ostringstream out;
    out << "name: \"" << robot.name << "\"\n";
    out << "gravity: " << list(robot.gravity) << "\n";
    out << "base_mount: " << frame(robot.base_mount, robot.base_mount_rpy) << "\n";
    out << "modules:\n";
    for (std::size_t i = 0; i < robot.modules.size(); ++i) {
        module_body(out, robot.modules[i], "    ", "  - ", i > 0);
    }
    const proto::ProtocolConfig& p = robot.protocol;
    const proto::WireScales& s = p.scales;
    char ethertype[16];
    std::snprintf(ethertype, sizeof ethertype, "0x%04X", static_cast<unsigned>(p.ethertype));
    out << "protocol:\n"
        << "  profile: " << proto::to_string(p.profile) << "\n"
        << "  ethertype: " << ethertype << "\n"
        << "  scales: {position: " << num(s.position) << ", joint_velocity: " << num(s.joint_velocity)
        << ", linear_velocity: " << num(s.linear_velocity) << ", angular_velocity: "
        << num(s.angular_velocity) << ", gravity: " << num(s.gravity) << ", force: " << num(s.force)
        << ", moment: " << num(s.moment) << ", torque: " << num(s.torque) << "}\n";
    const ControlGains& g = robot.control;
    out << "control:\n"
        << "  lambda: " << num(g.lambda) << "\n"
        << "  link_gain_linear: " << num(g.link_gain_linear) << "\n"
        << "  link_gain_angular: " << num(g.link_gain_angular) << "\n"
        << "  joint_gain: " << num(g.joint_gain) << "\n"
        << "  adaptation: " << (g.adaptation ? "true" : "false") << "\n"
        << "  link_update_gain: " << num(g.link_update_gain) << "\n"
        << "  joint_update_gain: " << num(g.joint_update_gain) << "\n"
        << "  bound_fraction: " << num(g.bound_fraction) << "\n";
    return out.str();
}

}  // namespace vdc
