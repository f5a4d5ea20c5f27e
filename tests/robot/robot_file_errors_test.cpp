// One test per class of robot-file error: the message must name the file, the line, the key
// and what is allowed.
#include <gtest/gtest.h>

#include <string>

#include "vdcbus/robot/robot_file.hpp"

namespace {

const std::string kGood = R"(name: t
gravity: [0, 0, -9.81]
modules:
  - name: a
    joint_frame: {xyz: [0, 0, 0.06], rpy: [0, 0, 0]}
    tip_frame: {xyz: [0, 0, 0.09], rpy: [1.5707963267948966, 0, 0]}
    proximal_link:
      mass: 1.1
      com: [0, 0, 0.03]
      inertia: {ixx: 0.001, iyy: 0.001, izz: 0.0015, ixy: 0, ixz: 0, iyz: 0}
    distal_link:
      mass: 1.5
      com: [0, -0.04, 0]
      inertia: {ixx: 0.002, iyy: 0.0018, izz: 0.002, ixy: 0, ixz: 0, iyz: 0}
    drive: {rotor_inertia: 0.05, coulomb: 0.4, viscous: 0.8, offset: 0}
    limits: {position: [-2.9, 2.9], velocity: 2.0, torque: 11.0}
  - name: b
    mount_rpy: [0, 0, 0.5]
    joint_frame: {xyz: [0, 0, 0.06], rpy: [0, 0, 0]}
    tip_frame: {xyz: [0, 0, 0.09], rpy: [0, 0, 0]}
    proximal_link:
      mass: 1.1
      com: [0, 0, 0.03]
      inertia: {ixx: 0.001, iyy: 0.001, izz: 0.0015, ixy: 0, ixz: 0, iyz: 0}
    distal_link:
      mass: 1.5
      com: [0, 0, -0.04]
      inertia: {ixx: 0.002, iyy: 0.002, izz: 0.0018, ixy: 0, ixz: 0, iyz: 0}
    drive: {rotor_inertia: 0.05, coulomb: 0.4, viscous: 0.8, offset: 0}
    limits: {position: [-2.9, 2.9], velocity: 2.0, torque: 11.0}
)";

// 1-based line of the n-th (0-based) occurrence of `marker` in `text`.
int line_of(const std::string& text, const std::string& marker, int n = 0) {
    std::size_t at = text.find(marker);
    for (int i = 0; i < n; ++i) at = text.find(marker, at + 1);
    EXPECT_NE(at, std::string::npos) << marker;
    return 1 + static_cast<int>(std::count(text.begin(), text.begin() + static_cast<long>(at), '\n'));
}

// Replace the n-th occurrence of `from` by `to`.
std::string edit(const std::string& from, const std::string& to, int n = 0) {
    std::string t = kGood;
    std::size_t at = t.find(from);
    for (int i = 0; i < n; ++i) at = t.find(from, at + 1);
    EXPECT_NE(at, std::string::npos) << from;
    return t.replace(at, from.size(), to);
}

// Parses `text`, expects a RobotFileError at `line` for `key`, with `problem` and `allowed`
// fragments in the message.
void expect_error(const std::string& text, int line, const std::string& key,
                  const std::string& problem, const std::string& allowed) {
    try {
        vdc::parse_robot_yaml(text, "bad.yaml");
        ADD_FAILURE() << "no error for key " << key;
    } catch (const vdc::RobotFileError& e) {
        const std::string what = e.what();
        EXPECT_EQ(e.file(), "bad.yaml");
        EXPECT_EQ(e.line(), line) << what;
        EXPECT_EQ(e.key(), key) << what;
        EXPECT_NE(what.find("bad.yaml:" + std::to_string(line) + ": " + key + ": "), std::string::npos) << what;
        EXPECT_NE(what.find(problem), std::string::npos) << what;
        EXPECT_NE(what.find("(allowed: "), std::string::npos) << what;
        EXPECT_NE(what.find(allowed), std::string::npos) << what;
    }
}

TEST(RobotFileErrors, GoodBaseParses) {
    const auto r = vdc::parse_robot_yaml(kGood, "good.yaml");
    ASSERT_EQ(r.modules.size(), 2u);
    EXPECT_NEAR(r.modules[1].mount_R(1, 0), std::sin(0.5), 1e-15);
}

TEST(RobotFileErrors, SyntaxError) {
    const std::string t = edit("    drive: {rotor_inertia: 0.05", "    drive: {rotor_inertia: [0.05", 1);
    try {
        vdc::parse_robot_yaml(t, "bad.yaml");
        ADD_FAILURE() << "no error";
    } catch (const vdc::RobotFileError& e) {
        const std::string what = e.what();
        EXPECT_EQ(e.file(), "bad.yaml");
        // yaml-cpp reports where it noticed the problem: on or after the broken line.
        EXPECT_GE(e.line(), line_of(t, "[0.05")) << what;
        EXPECT_NE(what.find("YAML syntax error"), std::string::npos) << what;
        EXPECT_NE(what.find("(allowed: valid YAML)"), std::string::npos) << what;
    }
}

TEST(RobotFileErrors, EmptyDocument) {
    expect_error("# nothing\n", 1, "(document)", "empty", "a YAML mapping");
}

TEST(RobotFileErrors, MissingRequiredKey) {
    const std::string t = edit("      mass: 1.5\n", "", 0);
    // The missing key is reported at the mapping that lacks it (distal_link's first line).
    expect_error(t, line_of(t, "      com: [0, -0.04, 0]"), "modules[0].distal_link.mass",
                 "missing required key 'mass'", "> 0 and <= 1000 (kg)");
}

TEST(RobotFileErrors, UnknownKeyListsAllowed) {
    const std::string t = edit("      mass: 1.1", "      mas: 1.1", 1);
    expect_error(t, line_of(t, "mas: 1.1"), "modules[1].proximal_link.mas", "unknown key 'mas'",
                 "mass, com, inertia");
    const std::string top = edit("gravity:", "gravty:");
    expect_error(top, 2, "gravty", "unknown key", "name, gravity, base_mount, modules, protocol, control");
}

TEST(RobotFileErrors, DuplicateKey) {
    const std::string t = edit("      mass: 1.1\n", "      mass: 1.1\n      mass: 1.2\n");
    expect_error(t, line_of(t, "mass: 1.2"), "modules[0].proximal_link.mass", "duplicate key", "each key once");
}

TEST(RobotFileErrors, WrongTypeOrNonNumeric) {
    const std::string t = edit("mass: 1.5", "mass: heavy", 0);
    expect_error(t, line_of(t, "heavy"), "modules[0].distal_link.mass", "'heavy' is not a number", "> 0 and <= 1000 (kg)");
    const std::string q = edit("mass: 1.5", "mass: \"1.5\"", 0);
    expect_error(q, line_of(q, "\"1.5\""), "modules[0].distal_link.mass", "quoted string", "> 0 and <= 1000 (kg)");
    const std::string l = edit("velocity: 2.0", "velocity: [2.0]", 1);
    expect_error(l, line_of(l, "[2.0]"), "modules[1].limits.velocity", "got a list", "> 0 and <= 100 (rad/s)");
    expect_error("name: t\ngravity: [0, 0, -9.81]\nmodules: 3\n", 3, "modules", "expected a list",
                 "non-empty list");
}

TEST(RobotFileErrors, WrongVectorLength) {
    const std::string t = edit("com: [0, 0, 0.03]", "com: [0, 0.03]", 1);
    expect_error(t, line_of(t, "[0, 0.03]"), "modules[1].proximal_link.com", "expected 3 numbers, got 2",
                 "3 finite numbers in [-10, 10] (m)");
    const std::string g = edit("gravity: [0, 0, -9.81]", "gravity: [0, -9.81]");
    expect_error(g, 2, "gravity", "expected 3 numbers, got 2", "3 finite numbers in [-100, 100] (m/s²");
}

TEST(RobotFileErrors, NonFinite) {
    const std::string t = edit("xyz: [0, 0, 0.09]", "xyz: [0, .inf, 0.09]", 0);
    expect_error(t, line_of(t, ".inf"), "modules[0].tip_frame.xyz[1]", "non-finite", "finite numbers in [-10, 10] (m)");
    const std::string g = edit("gravity: [0, 0, -9.81]", "gravity: [0, 0, .nan]");
    expect_error(g, 2, "gravity[2]", "non-finite", "finite numbers");
    const std::string big = edit("offset: 0", "offset: 1e999", 1);
    expect_error(big, line_of(big, "1e999"), "modules[1].drive.offset", "out of range", "finite number in [-10000, 10000] (N·m)");
}

TEST(RobotFileErrors, NonPositiveMass) {
    const std::string t = edit("mass: 1.1", "mass: 0", 0);
    expect_error(t, line_of(t, "mass: 0"), "modules[0].proximal_link.mass", "must be > 0, got 0", "> 0 and <= 1000 (kg)");
    const std::string n = edit("mass: 1.5", "mass: -2", 1);
    expect_error(n, line_of(n, "mass: -2"), "modules[1].distal_link.mass", "must be > 0", "> 0 and <= 1000 (kg)");
}

// Values far outside any module of a modular arm (1e300 would turn every clamp into a no-op)
// are refused naming the bound (docs/robot-file.md, "Bounds").
TEST(RobotFileErrors, ImplausibleValuesAreRefusedNamingTheBound) {
    const std::string m = edit("mass: 1.1", "mass: 1e300", 0);
    expect_error(m, line_of(m, "mass: 1e300"), "modules[0].proximal_link.mass", "implausibly large: 1e300",
                 "> 0 and <= 1000 (kg)");
    const std::string tq = edit("torque: 11.0", "torque: 1e308", 1);
    expect_error(tq, line_of(tq, "torque: 1e308"), "modules[1].limits.torque", "implausibly large: 1e308",
                 "> 0 and <= 10000 (N·m)");
    const std::string v = edit("velocity: 2.0", "velocity: 5e3", 0);
    expect_error(v, line_of(v, "velocity: 5e3"), "modules[0].limits.velocity", "implausibly large", "<= 100 (rad/s)");
    const std::string p = edit("position: [-2.9, 2.9]", "position: [-2.9, 1e6]", 0);
    expect_error(p, line_of(p, "[-2.9, 1e6]"), "modules[0].limits.position[1]", "implausibly large: 1e6",
                 "each in [-1000, 1000] (rad)");
    const std::string i = edit("ixx: 0.001", "ixx: 5e3", 0);
    expect_error(i, line_of(i, "ixx: 5e3"), "modules[0].proximal_link.inertia.ixx", "implausibly large",
                 "in [-1000, 1000] (kg·m²)");
    const std::string c = edit("com: [0, 0, 0.03]", "com: [1e20, 0, 0.03]", 0);
    expect_error(c, line_of(c, "com: [1e20"), "modules[0].proximal_link.com[0]", "implausibly large: 1e20",
                 "3 finite numbers in [-10, 10] (m)");
    const std::string g = edit("gravity: [0, 0, -9.81]", "gravity: [0, 0, -981]", 0);
    expect_error(g, line_of(g, "-981]"), "gravity[2]", "implausibly large", "in [-100, 100] (m/s², base frame)");
}

// limits.following_error: optional (0.5 rad when not given), > 0 and within the angle bound;
// the writer gives it back only when it is not the default (descriptor texts stay as they were).
TEST(RobotFileErrors, FollowingErrorIsOptionalBoundedAndRoundTrips) {
    const vdc::RobotDescription plain = vdc::parse_robot_yaml(kGood, "good.yaml");
    EXPECT_EQ(plain.modules[0].limits.following_error, vdc::kDefaultFollowingError);
    EXPECT_EQ(vdc::module_to_yaml(plain.modules[0]).find("following_error"), std::string::npos);
    const std::string t = edit("torque: 11.0}", "torque: 11.0, following_error: 0.05}", 0);
    const vdc::RobotDescription r = vdc::parse_robot_yaml(t, "fe.yaml");
    EXPECT_EQ(r.modules[0].limits.following_error, 0.05);
    const std::string text = vdc::module_to_yaml(r.modules[0]);
    EXPECT_NE(text.find("following_error: 0.05"), std::string::npos) << text;
    EXPECT_EQ(vdc::parse_module_yaml(text, "module.yaml").limits.following_error, 0.05);
    const std::string z = edit("torque: 11.0}", "torque: 11.0, following_error: 0}", 0);
    expect_error(z, line_of(z, "following_error: 0}"), "modules[0].limits.following_error", "must be > 0", "(rad)");
    const std::string big = edit("torque: 11.0}", "torque: 11.0, following_error: 1e9}", 0);
    expect_error(big, line_of(big, "following_error: 1e9"), "modules[0].limits.following_error", "implausibly large",
                 "<= 10 (rad)");
}

TEST(RobotFileErrors, InertiaNotPositiveDefinite) {
    // Eigenvalues of [[1,2,0],[2,1,0],[0,0,1]]e-3 are -1e-3, 1e-3, 3e-3.
    const std::string t = edit("{ixx: 0.001, iyy: 0.001, izz: 0.0015, ixy: 0,",
                               "{ixx: 0.001, iyy: 0.001, izz: 0.001, ixy: 0.002,", 1);
    expect_error(t, line_of(t, "ixy: 0.002"), "modules[1].proximal_link.inertia",
                 "not positive definite", "positive definite");
}

TEST(RobotFileErrors, InertiaBreaksTriangleInequality) {
    // Principal moments 1e-3, 1e-3, 2.5e-3: 2.5 > 1 + 1.
    const std::string t = edit("izz: 0.0015", "izz: 0.0025", 0);
    expect_error(t, line_of(t, "izz: 0.0025"), "modules[0].proximal_link.inertia",
                 "triangle inequality", "each are <= the sum of the other two");
    // Rotated so the violation hides in products of inertia: only the eigenvalues show it.
    // [[a,b,0],[b,a,0],[0,0,c]] has moments a-b, a+b, c; a=1.75, b=0.75, c=1 → 1, 2.5, 1 (e-3).
    const std::string r = edit("{ixx: 0.002, iyy: 0.0018, izz: 0.002, ixy: 0,",
                               "{ixx: 0.00175, iyy: 0.00175, izz: 0.001, ixy: 0.00075,", 0);
    expect_error(r, line_of(r, "ixy: 0.00075"), "modules[0].distal_link.inertia", "triangle inequality", "principal moments");
}

TEST(RobotFileErrors, FlatPlateOnTheTriangleBoundaryIsAccepted) {
    // A thin plate: izz = ixx + iyy exactly (within round-off); physical, must pass.
    const std::string t = edit("{ixx: 0.001, iyy: 0.001, izz: 0.0015,", "{ixx: 0.0007, iyy: 0.0011, izz: 0.0018,", 0);
    EXPECT_NO_THROW(vdc::parse_robot_yaml(t, "plate.yaml"));
}

TEST(RobotFileErrors, BadLimits) {
    const std::string p = edit("position: [-2.9, 2.9]", "position: [1.0, 1.0]", 0);
    expect_error(p, line_of(p, "[1.0, 1.0]"), "modules[0].limits.position", "min must be < max", "min < max, each in [-1000, 1000] (rad)");
    const std::string l = edit("position: [-2.9, 2.9]", "position: [-2.9]", 1);
    expect_error(l, line_of(l, "[-2.9]"), "modules[1].limits.position", "expected 2 numbers", "[min, max]");
    const std::string v = edit("velocity: 2.0", "velocity: 0", 0);
    expect_error(v, line_of(v, "velocity: 0"), "modules[0].limits.velocity", "must be > 0", "> 0 and <= 100 (rad/s)");
    const std::string tq = edit("torque: 11.0", "torque: -11", 1);
    expect_error(tq, line_of(tq, "torque: -11"), "modules[1].limits.torque", "must be > 0", "> 0 and <= 10000 (N·m)");
}

TEST(RobotFileErrors, BadDrive) {
    const std::string t = edit("viscous: 0.8", "viscous: -0.1", 1);
    expect_error(t, line_of(t, "viscous: -0.1"), "modules[1].drive.viscous", "must be >= 0", ">= 0 and <= 10000 (N·m·s/rad)");
    const std::string r = edit("rotor_inertia: 0.05", "rotor_inertia: -1e-3", 0);
    expect_error(r, line_of(r, "-1e-3"), "modules[0].drive.rotor_inertia", "must be >= 0", ">= 0 and <= 1000 (kg·m²");
    const std::string c = edit("coulomb: 0.4", "coulomb: -0.4", 0);
    expect_error(c, line_of(c, "-0.4"), "modules[0].drive.coulomb", "must be >= 0", ">= 0 and <= 10000 (N·m)");
}

// kGood with module b's drive written as a block with every scaling key, then `from` → `to`.
std::string scaled(const std::string& from = "", const std::string& to = "") {
    std::string t = edit("    drive: {rotor_inertia: 0.05, coulomb: 0.4, viscous: 0.8, offset: 0}\n",
                         "    drive:\n"
                         "      rotor_inertia: 0.05\n"
                         "      coulomb: 0.4\n"
                         "      viscous: 0.8\n"
                         "      offset: 0\n"
                         "      scaling:\n"
                         "        counts_per_revolution: 131072\n"
                         "        gear_ratio: 100\n"
                         "        position_offset: 0.25\n"
                         "        direction: -1\n"
                         "        rated_torque: 1.27\n",
                         1);
    if (from.empty()) return t;
    const std::size_t at = t.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    return t.replace(at, from.size(), to);
}

TEST(RobotFileErrors, ScalingParsesAndIsOptional) {
    const auto r = vdc::parse_robot_yaml(scaled(), "scaled.yaml");
    const vdc::DriveScaling& s = r.modules[1].drive.scaling;
    EXPECT_EQ(s.counts_per_revolution, 131072.0);
    EXPECT_EQ(s.gear_ratio, 100.0);
    EXPECT_EQ(s.position_offset, 0.25);
    EXPECT_EQ(s.direction, -1);
    EXPECT_EQ(s.rated_torque, 1.27);
    // Module a has none: every field keeps its "not given" default.
    const vdc::DriveScaling& none = r.modules[0].drive.scaling;
    EXPECT_EQ(none.counts_per_revolution, 0.0);
    EXPECT_EQ(none.gear_ratio, 1.0);
    EXPECT_EQ(none.position_offset, 0.0);
    EXPECT_EQ(none.direction, 1);
    EXPECT_EQ(none.rated_torque, 0.0);
    // Each key is optional on its own.
    const auto part = vdc::parse_robot_yaml(scaled("        gear_ratio: 100\n", ""), "part.yaml");
    EXPECT_EQ(part.modules[1].drive.scaling.gear_ratio, 1.0);
    EXPECT_EQ(part.modules[1].drive.scaling.counts_per_revolution, 131072.0);
}

TEST(RobotFileErrors, ScalingUnknownKey) {
    const std::string t = scaled("gear_ratio: 100", "gear: 100");
    expect_error(t, line_of(t, "gear: 100"), "modules[1].drive.scaling.gear", "unknown key 'gear'",
                 "counts_per_revolution, gear_ratio, position_offset, direction, rated_torque");
    expect_error(edit("offset: 0}", "offset: 0, scaling: 5}", 1), line_of(kGood, "offset: 0}", 1),
                 "modules[1].drive.scaling", "expected a mapping", "counts_per_revolution");
}

TEST(RobotFileErrors, ScalingCountsNotAnInteger) {
    const std::string t = scaled("131072", "131072.5");
    expect_error(t, line_of(t, "131072.5"), "modules[1].drive.scaling.counts_per_revolution",
                 "must be an integer, got 131072.5", "an integer from 1 to 9007199254740992");
}

TEST(RobotFileErrors, ScalingCountsBelowOneOrTooLarge) {
    const std::string z = scaled("131072", "0");
    expect_error(z, line_of(z, "counts_per_revolution: 0"), "modules[1].drive.scaling.counts_per_revolution",
                 "must be >= 1, got 0", "an integer from 1 to");
    const std::string n = scaled("131072", "-4096");
    expect_error(n, line_of(n, "-4096"), "modules[1].drive.scaling.counts_per_revolution", "must be >= 1, got -4096",
                 "an integer from 1 to");
    const std::string big = scaled("131072", "1e16");
    expect_error(big, line_of(big, "1e16"), "modules[1].drive.scaling.counts_per_revolution", "out of range: 1e16",
                 "to 9007199254740992");
}

TEST(RobotFileErrors, ScalingGearRatioNotPositive) {
    const std::string z = scaled("gear_ratio: 100", "gear_ratio: 0");
    expect_error(z, line_of(z, "gear_ratio: 0"), "modules[1].drive.scaling.gear_ratio", "must be > 0, got 0",
                 "the sign is direction's");
    const std::string n = scaled("gear_ratio: 100", "gear_ratio: -100");
    expect_error(n, line_of(n, "gear_ratio: -100"), "modules[1].drive.scaling.gear_ratio", "must be > 0, got -100",
                 "<= 1000000 (motor revolutions per joint revolution");
}

TEST(RobotFileErrors, ScalingDirectionNotPlusOrMinusOne) {
    for (const char* bad : {"0", "2", "-0.5"}) {
        const std::string t = scaled("direction: -1", std::string("direction: ") + bad);
        expect_error(t, line_of(t, std::string("direction: ") + bad), "modules[1].drive.scaling.direction",
                     std::string("must be 1 or -1, got ") + bad, "1 or -1");
    }
    const std::string w = scaled("direction: -1", "direction: reverse");
    expect_error(w, line_of(w, "reverse"), "modules[1].drive.scaling.direction", "'reverse' is not a number", "1 or -1");
}

TEST(RobotFileErrors, ScalingRatedTorqueNotPositive) {
    const std::string t = scaled("rated_torque: 1.27", "rated_torque: 0");
    expect_error(t, line_of(t, "rated_torque: 0"), "modules[1].drive.scaling.rated_torque", "must be > 0, got 0",
                 "> 0 and <= 10000 (N·m at the motor)");
    const std::string inf = scaled("rated_torque: 1.27", "rated_torque: .inf");
    expect_error(inf, line_of(inf, ".inf"), "modules[1].drive.scaling.rated_torque", "non-finite", "(N·m at the motor)");
}

TEST(RobotFileErrors, ScalingPositionOffsetNotFinite) {
    const std::string t = scaled("position_offset: 0.25", "position_offset: .nan");
    expect_error(t, line_of(t, ".nan"), "modules[1].drive.scaling.position_offset", "non-finite",
                 "a finite number in [-1000, 1000] (rad at the joint)");
}

TEST(RobotFileErrors, DuplicateModuleNames) {
    const std::string t = edit("  - name: b", "  - name: a");
    expect_error(t, line_of(t, "name: a", 1), "modules[1].name", "duplicate module name 'a'", "unique");
}

TEST(RobotFileErrors, BadName) {
    const std::string t = edit("  - name: b", "  - name: \"b c\"");
    expect_error(t, line_of(t, "\"b c\""), "modules[1].name", "invalid name", "A-Z a-z 0-9 _ - .");
}

TEST(RobotFileErrors, EmptyModulesList) {
    const std::string t = "name: t\ngravity: [0, 0, -9.81]\nmodules: []\n";
    expect_error(t, 3, "modules", "empty", "at least one module");
}

TEST(RobotFileErrors, MountRpyOnFirstModule) {
    const std::string t = edit("  - name: a\n", "  - name: a\n    mount_rpy: [0, 0, 1]\n");
    expect_error(t, line_of(t, "[0, 0, 1]"), "modules[0].mount_rpy", "not allowed on the first module",
                 "second and later modules");
}

TEST(RobotFileErrors, BadBaseMount) {
    const std::string t = edit("modules:\n", "base_mount: {xyz: [0, 0, 0]}\nmodules:\n");
    expect_error(t, 3, "base_mount.rpy", "missing required key 'rpy'", "3 finite numbers in [-10, 10] (rad");
}

TEST(RobotFileErrors, BadProtocolSection) {
    const std::string p = kGood + "protocol:\n  profile: huge16\n";
    expect_error(p, line_of(p, "huge16"), "protocol.profile", "unknown profile 'huge16'", "compact16 or full32");
    const std::string e = kGood + "protocol:\n  ethertype: 0x0500\n";
    expect_error(e, line_of(e, "0x0500"), "protocol.ethertype", "out of range", "0x0600 to 0xFFFF");
    const std::string s = kGood + "protocol:\n  scales: {force: 0}\n";
    expect_error(s, line_of(s, "force: 0"), "protocol.scales.force", "must be > 0", "> 0 and <= 1000000 (N)");
    const std::string u = kGood + "protocol:\n  scales: {forse: 1}\n";
    expect_error(u, line_of(u, "forse"), "protocol.scales.forse", "unknown key", "position, joint_velocity");
    const auto ok = vdc::parse_robot_yaml(kGood + "protocol:\n  profile: full32\n  ethertype: 0x88B6\n", "ok.yaml");
    EXPECT_EQ(ok.protocol.profile, vdc::proto::Profile::full32);
    EXPECT_EQ(ok.protocol.ethertype, 0x88B6);
}

TEST(RobotFileErrors, BadControlSection) {
    const std::string l = kGood + "control:\n  lambda: 0\n";
    expect_error(l, line_of(l, "lambda: 0"), "control.lambda", "must be > 0", "> 0 and <= 1000000 (1/s)");
    const std::string b = kGood + "control:\n  bound_fraction: 11\n";
    expect_error(b, line_of(b, "bound_fraction"), "control.bound_fraction", "out of range", "[0, 10]");
    const std::string g = kGood + "control:\n  joint_gain: -1\n";
    expect_error(g, line_of(g, "joint_gain"), "control.joint_gain", "must be >= 0", ">= 0");
    const std::string a = kGood + "control:\n  adaptation: maybe\n";
    expect_error(a, line_of(a, "maybe"), "control.adaptation", "expected true or false", "true or false");
    const auto ok = vdc::parse_robot_yaml(kGood + "control:\n  adaptation: true\n  lambda: 5\n", "ok.yaml");
    EXPECT_TRUE(ok.control.adaptation);
    EXPECT_EQ(ok.control.lambda, 5.0);
    EXPECT_EQ(ok.control.joint_gain, vdc::ControlGains{}.joint_gain);
}

TEST(RobotFileErrors, MissingFile) {
    try {
        vdc::load_robot_file("/nonexistent/vdc-robot.yaml");
        ADD_FAILURE() << "no error";
    } catch (const vdc::RobotFileError& e) {
        EXPECT_EQ(e.file(), "/nonexistent/vdc-robot.yaml");
        EXPECT_EQ(e.line(), 0);
        EXPECT_NE(std::string(e.what()).find("cannot open"), std::string::npos);
    }
}

TEST(RobotFileErrors, ModuleYamlErrorsUseItsOwnKeys) {
    try {
        vdc::parse_module_yaml("name: x\n", "descriptor from m3");
        ADD_FAILURE() << "no error";
    } catch (const vdc::RobotFileError& e) {
        EXPECT_EQ(e.file(), "descriptor from m3");
        EXPECT_EQ(e.key(), "joint_frame");
        EXPECT_EQ(e.line(), 1);
    }
}

}  // namespace
