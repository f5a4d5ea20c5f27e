// Robot-file reader: YAML → RobotDescription with every check of docs/robot-file.md.
// Every problem throws RobotFileError naming the file, the line, the key and what is allowed.
#include <yaml-cpp/yaml.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <charconv>
#include <cmath>
#include <fstream>
#include <initializer_list>
#include <set>
#include <sstream>
#include <string>
#include <system_error>
#include <vector>

#include "vdcbus/robot/robot_file.hpp"
#include "vdcbus/support/number_field.hpp"

namespace vdc {

namespace {

constexpr const char* kFinite = "a finite number";

// Plausibility bounds (docs/robot-file.md, "Bounds"): far beyond any module of a modular arm,
// yet a value off by orders of magnitude (or 1e300, which would make every safety clamp a
// no-op) is refused instead of driving the arm.
namespace bound {
constexpr double length = 10.0;           // m: frame offsets, centres of mass
constexpr double angle = 10.0;            // rad: rpy angles
constexpr double mass = 1000.0;           // kg, each link
constexpr double inertia = 1000.0;        // kg·m², each tensor entry and the rotor inertia
constexpr double torque = 1e4;            // N·m: torque limit, friction, offset, rated torque
constexpr double damping = 1e4;           // N·m·s/rad: viscous friction
constexpr double velocity = 100.0;        // rad/s: velocity limit
constexpr double joint_position = 1000.0; // rad: position limits and offsets (multi-turn joints)
constexpr double gear_ratio = 1e6;
constexpr double gravity = 100.0;         // m/s², each component
constexpr double gain = 1e6;              // control gains, in their units
constexpr double scale = 1e6;             // wire full scales, in their units
}  // namespace bound

std::string bound_text(double b) {
    if (b == std::floor(b) && b < 1e15) return std::to_string(static_cast<long long>(b));  // 1000000, not 1e+06
    std::ostringstream o;
    o << b;
    return o.str();
}

// What a bounded value allows, as the messages say it (also for a missing key).
std::string positive_text(double max, const char* unit) { return std::string(kFinite) + " > 0 and <= " + bound_text(max) + unit; }
std::string non_negative_text(double max, const char* unit) {
    return std::string(kFinite) + " >= 0 and <= " + bound_text(max) + unit;
}
std::string within_text(double max, const char* unit) {
    return std::string(kFinite) + " in [-" + bound_text(max) + ", " + bound_text(max) + "]" + unit;
}
std::string vec3_text(double max, const char* unit) {
    return "a list of 3 finite numbers in [-" + bound_text(max) + ", " + bound_text(max) + "]" + unit;
}

std::string join(std::initializer_list<const char*> items) {
    std::string out;
    for (const char* s : items) {
        if (!out.empty()) out += ", ";
        out += s;
    }
    return out;
}

std::string child(const std::string& path, const std::string& key) {
    return path.empty() ? key : path + "." + key;
}

std::string node_kind(const YAML::Node& n) {
    switch (n.Type()) {
        case YAML::NodeType::Null: return "nothing (null)";
        case YAML::NodeType::Scalar: return "the scalar '" + n.Scalar() + "'";
        case YAML::NodeType::Sequence: return "a list";
        case YAML::NodeType::Map: return "a mapping";
        default: return "an undefined node";
    }
}

class Reader {
public:
    explicit Reader(std::string file) : file_(std::move(file)) {}

    [[noreturn]] void fail(const YAML::Node& at, const std::string& key, const std::string& problem,
                           const std::string& allowed) const {
        throw RobotFileError(file_, line_of(at), key.empty() ? "(document)" : key, problem,
                             allowed);
    }

    static int line_of(const YAML::Node& n) {
        if (!n.IsDefined()) return 0;
        const YAML::Mark m = n.Mark();
        return m.line < 0 ? 0 : m.line + 1;
    }

    // A mapping whose keys are all in `allowed`, none twice.
    void check_map(const YAML::Node& n, const std::string& path,
                   std::initializer_list<const char*> allowed) const {
        if (!n.IsMap()) fail(n, path, "expected a mapping, got " + node_kind(n), "a mapping with keys " + join(allowed));
        std::set<std::string> seen;
        for (auto it = n.begin(); it != n.end(); ++it) {
            const YAML::Node k = it->first;  // a copy: it->first lives in the iterator's temporary proxy
            if (!k.IsScalar()) fail(k, path, "a key that is not a plain name", join(allowed));
            const std::string name = k.Scalar();
            if (std::find_if(allowed.begin(), allowed.end(),
                             [&](const char* a) { return name == a; }) == allowed.end()) {
                fail(k, child(path, name), "unknown key '" + name + "'", join(allowed));
            }
            if (!seen.insert(name).second) {
                fail(k, child(path, name), "duplicate key '" + name + "'", "each key once");
            }
        }
    }

    YAML::Node require(const YAML::Node& map, const std::string& path, const char* key,
                       const std::string& what) const {
        YAML::Node v = map[key];
        if (!v.IsDefined()) fail(map, child(path, key), "missing required key '" + std::string(key) + "'", what);
        return v;
    }

    double number(const YAML::Node& n, const std::string& key, const std::string& allowed) const {
        if (!n.IsScalar()) fail(n, key, "expected a number, got " + node_kind(n), allowed);
        if (n.Tag() == "!") fail(n, key, "expected a number, got the quoted string \"" + n.Scalar() + "\"", allowed);
        const std::string& s = n.Scalar();
        if (const auto v = support::to_finite_double(s)) return *v;
        // Refused; say why: a YAML or C spelling of inf/nan, a number too large, or no number.
        std::string lower = s;
        std::transform(lower.begin(), lower.end(), lower.begin(),
                       [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
        for (const char* bad : {".inf", "+.inf", "-.inf", ".nan", "inf", "+inf", "-inf", "nan", "-nan",
                                "infinity", "-infinity", "+infinity"}) {
            if (lower == bad) fail(n, key, "non-finite number '" + s + "'", allowed);
        }
        const char* first = s.data() + (!s.empty() && s[0] == '+' ? 1 : 0);
        double v = 0.0;
        const auto [ptr, ec] = std::from_chars(first, s.data() + s.size(), v);
        if (ec == std::errc::result_out_of_range && ptr == s.data() + s.size())
            fail(n, key, "number '" + s + "' is out of range", allowed);
        fail(n, key, "'" + s + "' is not a number", allowed);
    }

    double positive(const YAML::Node& n, const std::string& key, const std::string& unit, double max) const {
        const std::string allowed = positive_text(max, unit.c_str());
        const double v = number(n, key, allowed);
        if (!(v > 0.0)) fail(n, key, "must be > 0, got " + n.Scalar(), allowed);
        if (!(v <= max)) fail(n, key, "implausibly large: " + n.Scalar(), allowed);
        return v;
    }

    double non_negative(const YAML::Node& n, const std::string& key, const std::string& unit, double max) const {
        const std::string allowed = non_negative_text(max, unit.c_str());
        const double v = number(n, key, allowed);
        if (!(v >= 0.0)) fail(n, key, "must be >= 0, got " + n.Scalar(), allowed);
        if (!(v <= max)) fail(n, key, "implausibly large: " + n.Scalar(), allowed);
        return v;
    }

    // A finite number of magnitude at most `max`.
    double within(const YAML::Node& n, const std::string& key, const std::string& unit, double max) const {
        const std::string allowed = within_text(max, unit.c_str());
        const double v = number(n, key, allowed);
        if (!(std::abs(v) <= max)) fail(n, key, "implausibly large: " + n.Scalar(), allowed);
        return v;
    }

    std::vector<double> numbers(const YAML::Node& n, const std::string& key, std::size_t count,
                                const std::string& allowed) const {
        if (!n.IsSequence()) fail(n, key, "expected a list, got " + node_kind(n), allowed);
        if (n.size() != count) {
            fail(n, key, "expected " + std::to_string(count) + " numbers, got " + std::to_string(n.size()), allowed);
        }
        std::vector<double> out;
        for (std::size_t i = 0; i < count; ++i) {
            out.push_back(number(n[i], key + "[" + std::to_string(i) + "]", allowed));
        }
        return out;
    }

    // Three finite numbers, each of magnitude at most `max`.
    Vec3 vec3(const YAML::Node& n, const std::string& key, const std::string& unit, double max) const {
        const std::string allowed = vec3_text(max, unit.c_str());
        const auto v = numbers(n, key, 3, allowed);
        for (std::size_t i = 0; i < 3; ++i)
            if (!(std::abs(v[i]) <= max))
                fail(n[i], key + "[" + std::to_string(i) + "]", "implausibly large: " + n[i].Scalar(), allowed);
        return {v[0], v[1], v[2]};
    }

    bool boolean(const YAML::Node& n, const std::string& key) const {
        const std::string allowed = "true or false";
        if (!n.IsScalar() || n.Tag() == "!") fail(n, key, "expected true or false, got " + node_kind(n), allowed);
        const std::string& s = n.Scalar();
        if (s == "true" || s == "True" || s == "TRUE") return true;
        if (s == "false" || s == "False" || s == "FALSE") return false;
        fail(n, key, "expected true or false, got '" + s + "'", allowed);
    }

    std::string name(const YAML::Node& n, const std::string& key) const {
        const std::string allowed = "1 to 63 characters from A-Z a-z 0-9 _ - .";
        if (!n.IsScalar()) fail(n, key, "expected a name, got " + node_kind(n), allowed);
        const std::string& s = n.Scalar();
        const bool ok = !s.empty() && s.size() <= 63 &&
                        std::all_of(s.begin(), s.end(), [](unsigned char c) {
                            return std::isalnum(c) || c == '_' || c == '-' || c == '.';
                        });
        if (!ok) fail(n, key, "invalid name '" + s + "'", allowed);
        return s;
    }

    // {xyz, rpy} → Pose (rpy also returned for the exact round trip).
    Pose frame(const YAML::Node& n, const std::string& key, Vec3& rpy) const {
        check_map(n, key, {"xyz", "rpy"});
        Pose pose;
        pose.p = vec3(require(n, key, "xyz", vec3_text(bound::length, " (m)")), child(key, "xyz"), " (m)", bound::length);
        rpy = vec3(require(n, key, "rpy", vec3_text(bound::angle, " (rad: roll, pitch, yaw)")), child(key, "rpy"), " (rad: roll, pitch, yaw)",
                   bound::angle);
        pose.R = rpy_to_matrix(rpy);
        return pose;
    }

    RigidBody link(const YAML::Node& n, const std::string& key) const {
        check_map(n, key, {"mass", "com", "inertia"});
        RigidBody body;
        body.mass = positive(require(n, key, "mass", positive_text(bound::mass, " (kg)")), child(key, "mass"), " (kg)", bound::mass);
        body.com = vec3(require(n, key, "com", vec3_text(bound::length, " (m)")), child(key, "com"), " (m)", bound::length);
        const std::string ikey = child(key, "inertia");
        const YAML::Node in = require(n, key, "inertia", "a mapping with keys ixx, iyy, izz, ixy, ixz, iyz");
        check_map(in, ikey, {"ixx", "iyy", "izz", "ixy", "ixz", "iyz"});
        auto entry = [&](const char* k) {
            return within(require(in, ikey, k, within_text(bound::inertia, " (kg·m²)")), child(ikey, k), " (kg·m²)",
                          bound::inertia);
        };
        const double ixx = entry("ixx"), iyy = entry("iyy"), izz = entry("izz");
        const double ixy = entry("ixy"), ixz = entry("ixz"), iyz = entry("iyz");
        body.inertia << ixx, ixy, ixz, ixy, iyy, iyz, ixz, iyz, izz;
        check_inertia(body.inertia, in, ikey);
        return body;
    }

    // Physical inertia: positive definite, and principal moments obey I1 ≤ I2 + I3 (each).
    void check_inertia(const Mat3& I, const YAML::Node& at, const std::string& key) const {
        const std::string allowed =
            "a symmetric tensor [[ixx,ixy,ixz],[ixy,iyy,iyz],[ixz,iyz,izz]] that is positive "
            "definite and whose principal moments each are <= the sum of the other two";
        Eigen::SelfAdjointEigenSolver<Mat3> eig(I, Eigen::EigenvaluesOnly);
        const Vec3 l = eig.eigenvalues();  // ascending
        std::ostringstream moments;
        moments.precision(6);
        moments << l[0] << ", " << l[1] << ", " << l[2];
        if (!(l[0] > 0.0)) {
            fail(at, key, "inertia is not positive definite (principal moments " + moments.str() + ")", allowed);
        }
        // Relative tolerance 1e-12 of the trace: a flat plate (I3 = I1 + I2) passes despite
        // round-off in the eigenvalues (which is ~1e-16 of the largest one).
        const double tol = 1e-12 * (l[0] + l[1] + l[2]);
        if (l[2] > l[0] + l[1] + tol) {
            fail(at, key, "inertia breaks the triangle inequality (principal moments " + moments.str() + ")", allowed);
        }
    }

    // Optional as a whole and key by key: what is not given keeps DriveScaling's default.
    DriveScaling scaling(const YAML::Node& n, const std::string& key) const {
        check_map(n, key, {"counts_per_revolution", "gear_ratio", "position_offset", "direction", "rated_torque"});
        DriveScaling s;
        if (const YAML::Node v = n["counts_per_revolution"]; v.IsDefined()) {
            // 2^53: the largest count a double holds with every integer below it.
            const std::string k = child(key, "counts_per_revolution");
            const std::string allowed = "an integer from 1 to 9007199254740992 (encoder counts per motor revolution)";
            s.counts_per_revolution = number(v, k, allowed);
            if (!(s.counts_per_revolution >= 1.0)) fail(v, k, "must be >= 1, got " + v.Scalar(), allowed);
            if (!(s.counts_per_revolution <= 9007199254740992.0)) fail(v, k, "out of range: " + v.Scalar(), allowed);
            if (s.counts_per_revolution != std::floor(s.counts_per_revolution))
                fail(v, k, "must be an integer, got " + v.Scalar(), allowed);
        }
        if (const YAML::Node v = n["gear_ratio"]; v.IsDefined())
            s.gear_ratio = positive(v, child(key, "gear_ratio"),
                                    " (motor revolutions per joint revolution; the sign is direction's)", bound::gear_ratio);
        if (const YAML::Node v = n["position_offset"]; v.IsDefined())
            s.position_offset = within(v, child(key, "position_offset"), " (rad at the joint)", bound::joint_position);
        if (const YAML::Node v = n["direction"]; v.IsDefined()) {
            const std::string k = child(key, "direction");
            const std::string allowed = "1 or -1 (-1: the motor turns against the joint's z axis)";
            const double d = number(v, k, allowed);
            if (d != 1.0 && d != -1.0) fail(v, k, "must be 1 or -1, got " + v.Scalar(), allowed);
            s.direction = d > 0 ? 1 : -1;
        }
        if (const YAML::Node v = n["rated_torque"]; v.IsDefined())
            s.rated_torque = positive(v, child(key, "rated_torque"), " (N·m at the motor)", bound::torque);
        return s;
    }

    Drive drive(const YAML::Node& n, const std::string& key) const {
        check_map(n, key, {"rotor_inertia", "coulomb", "viscous", "offset", "scaling"});
        Drive d;
        d.rotor_inertia = non_negative(require(n, key, "rotor_inertia", non_negative_text(bound::inertia, " (kg·m², reflected to the joint)")), child(key, "rotor_inertia"), " (kg·m², reflected to the joint)", bound::inertia);
        d.coulomb = non_negative(require(n, key, "coulomb", non_negative_text(bound::torque, " (N·m)")), child(key, "coulomb"), " (N·m)", bound::torque);
        d.viscous = non_negative(require(n, key, "viscous", non_negative_text(bound::damping, " (N·m·s/rad)")), child(key, "viscous"), " (N·m·s/rad)", bound::damping);
        d.offset = within(require(n, key, "offset", within_text(bound::torque, " (N·m)")), child(key, "offset"), " (N·m)", bound::torque);
        if (const YAML::Node sc = n["scaling"]; sc.IsDefined()) d.scaling = scaling(sc, child(key, "scaling"));
        return d;
    }

    JointLimits limits(const YAML::Node& n, const std::string& key) const {
        check_map(n, key, {"position", "velocity", "torque", "following_error"});
        JointLimits lim;
        const std::string pkey = child(key, "position");
        const std::string pallowed = "[min, max], finite, min < max, each in [-" + bound_text(bound::joint_position) +
                                     ", " + bound_text(bound::joint_position) + "] (rad)";
        const YAML::Node pos = require(n, key, "position", pallowed);
        const auto p = numbers(pos, pkey, 2, pallowed);
        if (!(p[0] < p[1])) fail(pos, pkey, "min must be < max, got [" + pos[0].Scalar() + ", " + pos[1].Scalar() + "]", pallowed);
        for (std::size_t i = 0; i < 2; ++i)
            if (!(std::abs(p[i]) <= bound::joint_position))
                fail(pos[i], pkey + "[" + std::to_string(i) + "]", "implausibly large: " + pos[i].Scalar(), pallowed);
        lim.position_min = p[0];
        lim.position_max = p[1];
        lim.velocity = positive(require(n, key, "velocity", positive_text(bound::velocity, " (rad/s)")), child(key, "velocity"), " (rad/s)", bound::velocity);
        lim.torque = positive(require(n, key, "torque", positive_text(bound::torque, " (N·m)")), child(key, "torque"), " (N·m)", bound::torque);
        if (const YAML::Node v = n["following_error"]; v.IsDefined())
            lim.following_error = positive(v, child(key, "following_error"), " (rad)", bound::angle);
        return lim;
    }

    // A `modules:` entry; first = it is modules[0] of a robot (no mount_rpy there).
    ModuleDescriptor module(const YAML::Node& n, const std::string& key, bool first) const {
        check_map(n, key, {"name", "mount_rpy", "joint_frame", "tip_frame", "proximal_link",
                           "distal_link", "drive", "limits"});
        ModuleDescriptor m;
        m.name = name(require(n, key, "name", "a unique module name"), child(key, "name"));
        const YAML::Node mount = n["mount_rpy"];
        if (mount.IsDefined()) {
            if (first) {
                fail(mount, child(key, "mount_rpy"), "mount_rpy is not allowed on the first module",
                     "mount_rpy on the second and later modules only; the first module's pose is base_mount");
            }
            m.mount_rpy = vec3(mount, child(key, "mount_rpy"), " (rad: roll, pitch, yaw)", bound::angle);
            m.mount_R = rpy_to_matrix(m.mount_rpy);
        }
        m.joint_frame = frame(require(n, key, "joint_frame", "{xyz: [x,y,z], rpy: [r,p,y]}"), child(key, "joint_frame"), m.joint_rpy);
        m.tip_frame = frame(require(n, key, "tip_frame", "{xyz: [x,y,z], rpy: [r,p,y]}"), child(key, "tip_frame"), m.tip_rpy);
        const std::string link_what = "{mass, com, inertia: {ixx, iyy, izz, ixy, ixz, iyz}}";
        m.proximal_link = link(require(n, key, "proximal_link", link_what), child(key, "proximal_link"));
        m.distal_link = link(require(n, key, "distal_link", link_what), child(key, "distal_link"));
        m.drive = drive(require(n, key, "drive", "{rotor_inertia, coulomb, viscous, offset[, scaling]}"), child(key, "drive"));
        m.limits = limits(require(n, key, "limits", "{position: [min, max], velocity, torque[, following_error]}"),
                          child(key, "limits"));
        return m;
    }

    proto::ProtocolConfig protocol(const YAML::Node& n, const std::string& key) const {
        check_map(n, key, {"profile", "ethertype", "scales"});
        proto::ProtocolConfig cfg;
        if (const YAML::Node p = n["profile"]; p.IsDefined()) {
            const std::string allowed = std::string(proto::kProfileNames[0]) + " or " + std::string(proto::kProfileNames[1]);
            if (!p.IsScalar()) fail(p, child(key, "profile"), "expected a profile name, got " + node_kind(p), allowed);
            const auto profile = proto::parse_profile(p.Scalar());
            if (!profile) fail(p, child(key, "profile"), "unknown profile '" + p.Scalar() + "'", allowed);
            cfg.profile = *profile;
        }
        if (const YAML::Node e = n["ethertype"]; e.IsDefined()) {
            cfg.ethertype = ethertype(e, child(key, "ethertype"));
        }
        if (const YAML::Node s = n["scales"]; s.IsDefined()) {
            const std::string skey = child(key, "scales");
            check_map(s, skey, {"position", "joint_velocity", "linear_velocity", "angular_velocity",
                                "gravity", "force", "moment", "torque"});
            auto scale = [&](const char* k, double& out, const char* unit) {
                if (const YAML::Node v = s[k]; v.IsDefined()) out = positive(v, child(skey, k), unit, bound::scale);
            };
            proto::WireScales& w = cfg.scales;
            scale("position", w.position, " (rad)");
            scale("joint_velocity", w.joint_velocity, " (rad/s)");
            scale("linear_velocity", w.linear_velocity, " (m/s)");
            scale("angular_velocity", w.angular_velocity, " (rad/s)");
            scale("gravity", w.gravity, " (m/s²)");
            scale("force", w.force, " (N)");
            scale("moment", w.moment, " (N·m)");
            scale("torque", w.torque, " (N·m)");
        }
        return cfg;
    }

    std::uint16_t ethertype(const YAML::Node& n, const std::string& key) const {
        const std::string allowed = "an integer from 0x0600 to 0xFFFF (1536 to 65535)";
        if (!n.IsScalar() || n.Tag() == "!") fail(n, key, "expected an integer, got " + node_kind(n), allowed);
        const std::string& s = n.Scalar();
        int base = 10;
        const char* first = s.data();
        const char* last = s.data() + s.size();
        if (s.size() > 2 && s[0] == '0' && (s[1] == 'x' || s[1] == 'X')) {
            base = 16;
            first += 2;
        }
        unsigned long v = 0;
        auto [ptr, ec] = std::from_chars(first, last, v, base);
        if (ec != std::errc() || ptr != last || first == last) fail(n, key, "'" + s + "' is not an integer", allowed);
        if (v < 0x0600 || v > 0xFFFF) fail(n, key, "ethertype " + s + " is out of range", allowed);
        return static_cast<std::uint16_t>(v);
    }

    ControlGains control(const YAML::Node& n, const std::string& key) const {
        check_map(n, key, {"lambda", "link_gain_linear", "link_gain_angular", "joint_gain",
                           "adaptation", "link_update_gain", "joint_update_gain", "bound_fraction"});
        ControlGains g;
        if (const YAML::Node v = n["lambda"]; v.IsDefined()) g.lambda = positive(v, child(key, "lambda"), " (1/s)", bound::gain);
        auto nn = [&](const char* k, double& out, const char* unit) {
            if (const YAML::Node v = n[k]; v.IsDefined()) out = non_negative(v, child(key, k), unit, bound::gain);
        };
        nn("link_gain_linear", g.link_gain_linear, " (N·s/m)");
        nn("link_gain_angular", g.link_gain_angular, " (N·m·s/rad)");
        nn("joint_gain", g.joint_gain, " (N·m·s/rad)");
        nn("link_update_gain", g.link_update_gain, "");
        nn("joint_update_gain", g.joint_update_gain, "");
        if (const YAML::Node v = n["adaptation"]; v.IsDefined()) g.adaptation = boolean(v, child(key, "adaptation"));
        if (const YAML::Node v = n["bound_fraction"]; v.IsDefined()) {
            const std::string k = child(key, "bound_fraction");
            const std::string allowed = "a finite number in [0, 10]";
            g.bound_fraction = number(v, k, allowed);
            if (!(g.bound_fraction >= 0.0 && g.bound_fraction <= 10.0)) fail(v, k, "out of range: " + v.Scalar(), allowed);
        }
        return g;
    }

    RobotDescription robot(const YAML::Node& root) const {
        check_map(root, "", {"name", "gravity", "base_mount", "modules", "protocol", "control"});
        RobotDescription r;
        r.source_file = file_;
        r.name = name(require(root, "", "name", "a robot name"), "name");
        r.gravity = vec3(require(root, "", "gravity", vec3_text(bound::gravity, " (m/s², base frame)")), "gravity", " (m/s², base frame)",
                         bound::gravity);
        if (const YAML::Node b = root["base_mount"]; b.IsDefined()) r.base_mount = frame(b, "base_mount", r.base_mount_rpy);
        const YAML::Node mods = require(root, "", "modules", "a non-empty list of modules");
        if (!mods.IsSequence()) fail(mods, "modules", "expected a list, got " + node_kind(mods), "a non-empty list of modules");
        if (mods.size() == 0) fail(mods, "modules", "the modules list is empty", "at least one module");
        std::set<std::string> names;
        for (std::size_t i = 0; i < mods.size(); ++i) {
            const std::string key = "modules[" + std::to_string(i) + "]";
            r.modules.push_back(module(mods[i], key, i == 0));
            if (!names.insert(r.modules.back().name).second) {
                fail(mods[i]["name"], key + ".name", "duplicate module name '" + r.modules.back().name + "'", "names unique within the robot");
            }
        }
        if (const YAML::Node p = root["protocol"]; p.IsDefined()) r.protocol = protocol(p, "protocol");
        if (const YAML::Node c = root["control"]; c.IsDefined()) r.control = control(c, "control");
        return r;
    }

    YAML::Node load(const std::string& text) const {
        try {
            YAML::Node root = YAML::Load(text);
            if (!root.IsDefined() || root.IsNull()) {
                throw RobotFileError(file_, 1, "(document)", "the document is empty", "a YAML mapping");
            }
            return root;
        } catch (const YAML::ParserException& e) {
            throw RobotFileError(file_, e.mark.line < 0 ? 0 : e.mark.line + 1, "(document)",
                                 "YAML syntax error: " + e.msg, "valid YAML");
        }
    }

private:
    std::string file_;
};

}  // namespace

RobotDescription parse_robot_yaml(const std::string& text, const std::string& source_name) {
    Reader reader(source_name);
    return reader.robot(reader.load(text));
}

ModuleDescriptor parse_module_yaml(const std::string& text, const std::string& source_name) {
    Reader reader(source_name);
    return reader.module(reader.load(text), "", false);
}

RobotDescription load_robot_file(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw RobotFileError(path, 0, "(file)", "cannot open the file", "a readable robot file");
    std::ostringstream text;
    text << in.rdbuf();
    if (in.bad()) throw RobotFileError(path, 0, "(file)", "read error", "a readable robot file");
    return parse_robot_yaml(text.str(), path);
}

}  // namespace vdc
