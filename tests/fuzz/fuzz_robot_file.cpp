// libFuzzer target for the robot-file reader (vdc::parse_robot_yaml): the input is the file's
// text. RobotFileError is the documented refusal and fine; anything else thrown, a crash or a
// sanitizer report is a failure, and so is an accepted file that breaks a bound of
// docs/robot-file.md ("Bounds" and the schema's ranges) or does not round-trip through the
// writer (robot_to_yaml, then parse again: the same text, the same numbers).
#include <cctype>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>

#include <Eigen/Eigenvalues>

#include "vdcbus/robot/robot_file.hpp"

using namespace vdc;

namespace {

void check(bool ok) {
    if (!ok) __builtin_trap();
}

// |x| <= b and finite (NaN fails every comparison).
bool within(double x, double b) { return x >= -b && x <= b; }
bool in(double x, double lo, double hi) { return x >= lo && x <= hi; }
template <class V>
bool all_within(const V& v, double b) {
    for (int i = 0; i < v.size(); ++i)
        if (!within(v[i], b)) return false;
    return true;
}
// Equal numbers (-0 == 0: a rotation matrix rebuilt from its angles may carry either zero).
bool same(double a, double b) { return a == b; }
template <class V>
bool same_all(const V& a, const V& b) {
    for (int i = 0; i < a.size(); ++i)
        if (!same(a.data()[i], b.data()[i])) return false;
    return true;
}

bool name_ok(const std::string& s) {
    if (s.empty() || s.size() > 63) return false;
    for (unsigned char c : s)
        if (!(std::isalnum(c) || c == '_' || c == '-' || c == '.')) return false;
    return true;
}

void check_body(const RigidBody& b) {
    check(b.mass > 0.0 && b.mass <= 1000.0);
    check(all_within(b.com, 10.0));
    check(all_within(b.inertia.reshaped(), 1000.0));
    check(b.inertia.isApprox(b.inertia.transpose(), 0.0));  // written from six entries
    // Positive definite and within the triangle inequality (tolerance 1e-12 of the trace).
    const Eigen::SelfAdjointEigenSolver<Mat3> eig(b.inertia);
    const Vec3 m = eig.eigenvalues();
    const double tol = 1e-12 * b.inertia.trace();
    // 10x the reader's tolerance: this solver's rounding is not the reader's.
    check(m.minCoeff() > -10 * tol);
    for (int i = 0; i < 3; ++i) check(m[i] <= m.sum() - m[i] + 10 * tol);
}

// Every bound the docs give an accepted file.
void check_bounds(const RobotDescription& r) {
    check(name_ok(r.name));
    check(all_within(r.gravity, 100.0));
    check(all_within(r.base_mount.p, 10.0) && all_within(r.base_mount_rpy, 10.0));
    check(!r.modules.empty());
    check(r.modules[0].mount_rpy.isZero(0.0));  // no mount_rpy on the first module
    for (std::size_t k = 0; k < r.modules.size(); ++k) {
        const ModuleDescriptor& m = r.modules[k];
        check(name_ok(m.name));
        for (std::size_t j = 0; j < k; ++j) check(r.modules[j].name != m.name);
        check(all_within(m.mount_rpy, 10.0) && all_within(m.joint_rpy, 10.0) && all_within(m.tip_rpy, 10.0));
        check(all_within(m.joint_frame.p, 10.0) && all_within(m.tip_frame.p, 10.0));
        // The matrices are rotations of those angles.
        for (const Mat3* R : {&m.mount_R, &m.joint_frame.R, &m.tip_frame.R})
            check((*R * R->transpose() - Mat3::Identity()).cwiseAbs().maxCoeff() < 1e-12);
        check_body(m.proximal_link);
        check_body(m.distal_link);
        const Drive& d = m.drive;
        check(in(d.rotor_inertia, 0.0, 1000.0) && in(d.coulomb, 0.0, 10000.0) && in(d.viscous, 0.0, 10000.0) &&
              within(d.offset, 10000.0));
        const DriveScaling& s = d.scaling;
        check(s.counts_per_revolution == 0 ||
              (s.counts_per_revolution >= 1 && s.counts_per_revolution <= 9007199254740992.0 &&
               s.counts_per_revolution == std::floor(s.counts_per_revolution)));
        check(s.gear_ratio > 0.0 && s.gear_ratio <= 1e6);
        check(within(s.position_offset, 1000.0));
        check(s.direction == 1 || s.direction == -1);
        check(in(s.rated_torque, 0.0, 10000.0));
        const JointLimits& l = m.limits;
        check(within(l.position_min, 1000.0) && within(l.position_max, 1000.0) && l.position_min < l.position_max);
        check(l.velocity > 0.0 && l.velocity <= 100.0);
        check(l.torque > 0.0 && l.torque <= 10000.0);
        check(l.following_error > 0.0 && l.following_error <= 10.0);
    }
    const proto::WireScales& w = r.protocol.scales;
    for (double s : {w.position, w.joint_velocity, w.linear_velocity, w.angular_velocity, w.gravity, w.force,
                     w.moment, w.torque})
        check(s > 0.0 && s <= 1e6);
    check(r.protocol.ethertype >= 0x0600);
    check(r.protocol.profile == proto::Profile::compact16 || r.protocol.profile == proto::Profile::full32);
    const ControlGains& g = r.control;
    check(g.lambda > 0.0 && g.lambda <= 1e6);
    for (double x : {g.link_gain_linear, g.link_gain_angular, g.joint_gain, g.link_update_gain, g.joint_update_gain})
        check(in(x, 0.0, 1e6));
    check(in(g.bound_fraction, 0.0, 10.0));
}

bool same_module(const ModuleDescriptor& a, const ModuleDescriptor& b) {
    return a.name == b.name && same_all(a.mount_R, b.mount_R) && same_all(a.joint_frame.R, b.joint_frame.R) &&
           same_all(a.joint_frame.p, b.joint_frame.p) && same_all(a.tip_frame.R, b.tip_frame.R) &&
           same_all(a.tip_frame.p, b.tip_frame.p) && same(a.proximal_link.mass, b.proximal_link.mass) &&
           same_all(a.proximal_link.com, b.proximal_link.com) && same_all(a.proximal_link.inertia, b.proximal_link.inertia) &&
           same(a.distal_link.mass, b.distal_link.mass) && same_all(a.distal_link.com, b.distal_link.com) &&
           same_all(a.distal_link.inertia, b.distal_link.inertia) && same(a.drive.rotor_inertia, b.drive.rotor_inertia) &&
           same(a.drive.coulomb, b.drive.coulomb) && same(a.drive.viscous, b.drive.viscous) &&
           same(a.drive.offset, b.drive.offset) &&
           same(a.drive.scaling.counts_per_revolution, b.drive.scaling.counts_per_revolution) &&
           same(a.drive.scaling.gear_ratio, b.drive.scaling.gear_ratio) &&
           same(a.drive.scaling.position_offset, b.drive.scaling.position_offset) &&
           a.drive.scaling.direction == b.drive.scaling.direction &&
           same(a.drive.scaling.rated_torque, b.drive.scaling.rated_torque) &&
           same(a.limits.position_min, b.limits.position_min) && same(a.limits.position_max, b.limits.position_max) &&
           same(a.limits.velocity, b.limits.velocity) && same(a.limits.torque, b.limits.torque) &&
           same(a.limits.following_error, b.limits.following_error) && same_all(a.mount_rpy, b.mount_rpy) &&
           same_all(a.joint_rpy, b.joint_rpy) && same_all(a.tip_rpy, b.tip_rpy);
}

bool same_robot(const RobotDescription& a, const RobotDescription& b) {
    if (a.name != b.name || !same_all(a.gravity, b.gravity) || !same_all(a.base_mount.p, b.base_mount.p) ||
        !same_all(a.base_mount.R, b.base_mount.R) || !same_all(a.base_mount_rpy, b.base_mount_rpy) ||
        a.modules.size() != b.modules.size())
        return false;
    for (std::size_t k = 0; k < a.modules.size(); ++k)
        if (!same_module(a.modules[k], b.modules[k])) return false;
    const proto::WireScales &x = a.protocol.scales, &y = b.protocol.scales;
    const ControlGains &g = a.control, &h = b.control;
    return a.protocol.profile == b.protocol.profile && a.protocol.ethertype == b.protocol.ethertype &&
           same(x.position, y.position) && same(x.joint_velocity, y.joint_velocity) &&
           same(x.linear_velocity, y.linear_velocity) && same(x.angular_velocity, y.angular_velocity) &&
           same(x.gravity, y.gravity) && same(x.force, y.force) && same(x.moment, y.moment) && same(x.torque, y.torque) &&
           same(g.lambda, h.lambda) && same(g.link_gain_linear, h.link_gain_linear) &&
           same(g.link_gain_angular, h.link_gain_angular) && same(g.joint_gain, h.joint_gain) &&
           g.adaptation == h.adaptation && same(g.link_update_gain, h.link_update_gain) &&
           same(g.joint_update_gain, h.joint_update_gain) && same(g.bound_fraction, h.bound_fraction);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    if (size > 64 * 1024) return 0;  // the shipped files are 3-12 KiB; bigger inputs only slow the search
    const std::string text(reinterpret_cast<const char*>(data), size);
    RobotDescription r;
    try {
        r = parse_robot_yaml(text, "fuzz.yaml");
    } catch (const RobotFileError& e) {
        check(e.line() >= 0 && std::string(e.what()).rfind("fuzz.yaml:", 0) == 0);
        return 0;
    }
    check_bounds(r);
    // The writer's text reads back to the same robot, and writing that gives the same text.
    const std::string written = robot_to_yaml(r);
    RobotDescription back;
    try {
        back = parse_robot_yaml(written, "written.yaml");
    } catch (const RobotFileError&) {
        check(false);  // the writer produced a file its own reader refuses
    }
    check(same_robot(r, back));
    check(robot_to_yaml(back) == written);
    // Each module's descriptor text (what a module sends its master) round-trips too.
    for (const ModuleDescriptor& m : r.modules) {
        const ModuleDescriptor d = parse_module_yaml(module_to_yaml(m), "descriptor");
        check(same_module(m, d));
    }
    return 0;
}
