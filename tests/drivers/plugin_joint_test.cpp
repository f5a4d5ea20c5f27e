// PluginJoint through make_joint: the example plugin's contract with values (power-on state,
// enable, brake, the model's steps, faults), its ARGS errors, and the adapter's errors with
// two test plugins: a bad path, a library without the entry, another ABI version, a driver
// with a missing function, a plugin that cannot open its drive; the module's values reach the
// entry; the destructor switches off before it destroys.
#include <dlfcn.h>
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "vdcbus/drivers/joint_factory.hpp"
#include "vdcbus/drivers/plugin_joint.hpp"
#include "vdcbus/robot/robot_file.hpp"
#include "vdcbus/rt/allocation_guard.hpp"

namespace {

using namespace vdc;
using namespace vdc::drv;

const std::string kExample = VDC_JOINT_EXAMPLE_PLUGIN;
const std::string kModes = VDC_TEST_PLUGIN_MODES;
const std::string kNoEntry = VDC_TEST_PLUGIN_NO_ENTRY;

const ModuleDescriptor& m3() {
    static const ModuleDescriptor d =
        load_robot_file(std::string(VDCBUS_SOURCE_DIR) + "/robots/demo6.yaml").modules[2];
    return d;
}

std::unique_ptr<JointHardware> example(const std::string& args) {
    return make_joint("plugin:" + kExample + ":" + args, {3, m3()});
}

template <class E>
std::string error_of(const std::string& uri) {
    try {
        make_joint(uri, {3, m3()});
    } catch (const E& e) {
        return e.what();
    } catch (const std::exception& e) {
        return std::string("another exception: ") + e.what();
    }
    return "no error";
}

JointReading read(JointHardware& j) {
    JointReading r;
    EXPECT_TRUE(j.read(r));
    return r;
}

TEST(PluginJoint, ExamplePowersOnDisabledBrakedAtRest) {
    const auto j = example("q0=0.25");
    ASSERT_NE(dynamic_cast<PluginJoint*>(j.get()), nullptr);
    const JointReading r = read(*j);
    EXPECT_EQ(r.position, 0.25);
    EXPECT_EQ(r.velocity, 0.0);
    EXPECT_TRUE(r.has_velocity);
    EXPECT_EQ(r.sample, 1u);
    EXPECT_EQ(j->faults(), fault::none);
    // Not enabled: refused, and time does not pass.
    EXPECT_FALSE(j->command_torque(1.0));
    EXPECT_EQ(read(*j).sample, 1u);
    EXPECT_EQ(read(*j).position, 0.25);
}

TEST(PluginJoint, ExampleFollowsItsModelExactly) {
    // J = 0.01, no spring, no damping, dt = 1 ms: 0.5 N·m gives 50 rad/s²; semi-implicit
    // Euler after m free steps: v = 50·m·dt, q = 50·dt²·m(m+1)/2.
    const auto j = example("inertia=0.01,stiffness=0,damping=0,dt=0.001");
    ASSERT_TRUE(j->enable());
    // The brake is engaged: the step passes, the joint is held.
    ASSERT_TRUE(j->command_torque(0.5));
    EXPECT_EQ(read(*j).position, 0.0);
    EXPECT_EQ(read(*j).sample, 2u);
    j->set_brake(false);
    const rt::AllocationGuard guard;
    for (int m = 1; m <= 200; ++m) {
        ASSERT_TRUE(j->command_torque(0.5));
        JointReading r;
        ASSERT_TRUE(j->read(r));
        ASSERT_NEAR(r.velocity, 50.0 * m * 1e-3, 1e-12) << m;
        ASSERT_NEAR(r.position, 50.0 * 1e-6 * m * (m + 1) / 2.0, 1e-12) << m;
        ASSERT_EQ(r.sample, static_cast<std::uint64_t>(m + 2));
    }
    EXPECT_EQ(guard.allocations(), 0u);
    // Disabled: refused and frozen; braked again: held, velocity zero.
    j->disable();
    EXPECT_FALSE(j->command_torque(0.5));
    EXPECT_NEAR(read(*j).position, 50.0 * 1e-6 * 200 * 201 / 2.0, 1e-12);
    ASSERT_TRUE(j->enable());
    j->set_brake(true);
    ASSERT_TRUE(j->command_torque(0.5));
    EXPECT_EQ(read(*j).velocity, 0.0);
    EXPECT_NEAR(read(*j).position, 1.005, 1e-12);
}

TEST(PluginJoint, ExampleSpringAndDamperMatchTheRecursion) {
    const double J = 0.02, k = 3.0, c = 0.05, dt = 0.002, q0 = 0.1;
    const auto j = example("inertia=0.02,stiffness=3,damping=0.05,dt=0.002,q0=0.1");
    ASSERT_TRUE(j->enable());
    j->set_brake(false);
    double q = q0, v = 0, energy0 = 0.5 * k * q0 * q0;
    for (int i = 0; i < 2000; ++i) {
        ASSERT_TRUE(j->command_torque(0.0));
        v += (0.0 - k * q - c * v) / J * dt;
        q += v * dt;
    }
    const JointReading r = read(*j);
    EXPECT_NEAR(r.position, q, 1e-12);
    EXPECT_NEAR(r.velocity, v, 1e-12);
    // 4 s of a lightly damped 12.2 rad/s oscillator: the energy decayed by e^(-c/J·t) ≈ 4.5e-5.
    const double energy = 0.5 * J * v * v + 0.5 * k * q * q;
    EXPECT_LT(energy, 1e-3 * energy0);
    EXPECT_GT(energy, 1e-6 * energy0);
}

TEST(PluginJoint, ExampleOverCurrentLatchesUntilCleared) {
    const auto j = example("torque_limit=1");
    ASSERT_TRUE(j->enable());
    j->set_brake(false);
    EXPECT_TRUE(j->command_torque(1.0));  // at the limit: fine
    EXPECT_FALSE(j->command_torque(-1.5));
    EXPECT_EQ(j->faults(), fault::over_current);
    EXPECT_FALSE(j->command_torque(0.1));  // the drive switched itself off
    EXPECT_FALSE(j->enable());             // latched
    j->clear_faults();
    EXPECT_EQ(j->faults(), fault::none);
    EXPECT_TRUE(j->enable());
    EXPECT_TRUE(j->command_torque(0.1));
}

TEST(PluginJoint, ExamplePositionLimitStaysWhileItsCausePersists) {
    const auto j = example("inertia=0.01,damping=0,travel=0.01");
    ASSERT_TRUE(j->enable());
    j->set_brake(false);
    int steps = 0;
    while (j->faults() == fault::none && steps < 1000) {
        ASSERT_TRUE(j->command_torque(1.0));
        ++steps;
    }
    // 100 rad/s²: q = 1e-4·m(m+1)/2 passes 0.01 at m = 14.
    EXPECT_EQ(steps, 14);
    EXPECT_EQ(j->faults(), fault::position_limit);
    EXPECT_GT(read(*j).position, 0.01);
    EXPECT_FALSE(j->command_torque(-1.0));  // switched off
    j->clear_faults();
    EXPECT_EQ(j->faults(), fault::position_limit);  // still beyond travel
    EXPECT_FALSE(j->enable());
}

TEST(PluginJoint, ExampleArgumentErrorsAreBadUris) {
    const std::string base = "plugin:" + kExample + ":";
    struct Case {
        const char* args;
        const char* says;
    };
    for (const Case& c : {Case{"mass=1", "unknown key 'mass' (allowed: inertia, stiffness, damping, dt, q0, "
                                         "torque_limit, travel)"},
                          Case{"inertia=-1", "inertia: -1 is out of range (allowed: a finite number > 0 (kg·m²))"},
                          Case{"inertia=0", "inertia: 0 is out of range"},
                          Case{"damping=abc", "damping: 'abc' is not a number (allowed: a finite number >= 0"},
                          Case{"stiffness=inf", "stiffness: inf is out of range"},
                          Case{"dt=2", "dt: 2 is out of range (allowed: a number in (0, 1]"},
                          Case{"q0=", "q0: '' is not a number"},
                          Case{"inertia=1,inertia=2", "inertia given twice"},
                          Case{"inertia", "'inertia' is not key=value"},
                          Case{"inertia=1,", "empty item after the last ','"}}) {
        const std::string e = error_of<JointUriError>(base + c.args);
        EXPECT_NE(e.find("joint '" + base + c.args + "': plugin " + kExample + ": arguments '" + c.args +
                         "' refused: "),
                  std::string::npos)
            << e;
        EXPECT_NE(e.find(c.says), std::string::npos) << e;
    }
    EXPECT_NE(example(""), nullptr);  // no ARGS: every default
    EXPECT_NE(make_joint("plugin:" + kExample, {3, m3()}), nullptr);
}

TEST(PluginJoint, BadPathNamesPathAndDlerror) {
    const std::string e = error_of<JointUriError>("plugin:/nonexistent/libnothing.so:x=1");
    EXPECT_NE(e.find("plugin /nonexistent/libnothing.so cannot be loaded: /nonexistent/libnothing.so: cannot open "
                     "shared object file: No such file or directory"),
              std::string::npos)
        << e;
    const std::string bare = error_of<JointUriError>("plugin:libvdc-no-such-plugin.so");
    EXPECT_NE(bare.find("give a path such as ./libvdc-no-such-plugin.so"), std::string::npos) << bare;
}

TEST(PluginJoint, LibraryWithoutTheEntryIsRefused) {
    const std::string e = error_of<JointUriError>("plugin:" + kNoEntry);
    EXPECT_NE(e.find("plugin " + kNoEntry + " is not a joint plugin: "), std::string::npos) << e;
    EXPECT_NE(e.find("undefined symbol: vdc_joint_plugin_v1"), std::string::npos) << e;  // dlerror()'s words
    EXPECT_NE(e.find("it must export vdc_joint_plugin_v1"), std::string::npos) << e;
}

TEST(PluginJoint, AnotherAbiVersionIsRefusedWithBoth) {
    const std::string e = error_of<JointUriError>("plugin:" + kModes + ":abi=2");
    EXPECT_NE(e.find("plugin " + kModes + " speaks joint plugin ABI version 2, this program speaks version 1"),
              std::string::npos)
        << e;
    EXPECT_NE(error_of<JointUriError>("plugin:" + kModes + ":abi=0").find("ABI version 0,"), std::string::npos);
}

// The test plugin's record of calls, read through a handle of our own (it keeps the library
// loaded, and its record, across the PluginJoints that come and go).
struct ModesLog {
    void* lib = ::dlopen(kModes.c_str(), RTLD_NOW | RTLD_LOCAL);
    std::string calls() const { return reinterpret_cast<const char* (*)()>(::dlsym(lib, "test_plugin_calls"))(); }
    void reset() const { reinterpret_cast<void (*)()>(::dlsym(lib, "test_plugin_reset"))(); }
    ~ModesLog() { ::dlclose(lib); }
};

TEST(PluginJoint, MissingFunctionIsRefusedAndTheDriverDestroyed) {
    const ModesLog log;
    ASSERT_NE(log.lib, nullptr) << ::dlerror();
    log.reset();
    EXPECT_EQ(error_of<JointUriError>("plugin:" + kModes + ":null=faults"),
              "joint 'plugin:" + kModes + ":null=faults': plugin " + kModes + ": its driver has no 'faults' function");
    EXPECT_EQ(log.calls(), "destroy");
    log.reset();
    EXPECT_NE(error_of<JointUriError>("plugin:" + kModes + ":null=destroy").find("has no 'destroy' function"),
              std::string::npos);
    EXPECT_EQ(log.calls(), "");
}

TEST(PluginJoint, CallsPassThroughAndTheDestructorSwitchesOffFirst) {
    const ModesLog log;
    ASSERT_NE(log.lib, nullptr) << ::dlerror();
    log.reset();
    {
        const auto j = make_joint("plugin:" + kModes, {3, m3()});
        const JointReading r = read(*j);
        EXPECT_EQ(r.position, 0.5);
        EXPECT_EQ(r.velocity, -0.25);
        EXPECT_TRUE(r.has_velocity);
        EXPECT_EQ(r.sample, 42u);
        EXPECT_TRUE(j->enable());
        EXPECT_TRUE(j->command_torque(2.5));
        EXPECT_FALSE(j->command_torque(200.0));
        j->set_brake(false);
        EXPECT_EQ(j->faults(), fault::over_temperature);
        j->clear_faults();
        j->disable();
    }
    EXPECT_EQ(log.calls(),
              "read,enable,command_torque(2.5),command_torque(200),set_brake(0),faults,clear_faults,disable,"
              "disable,set_brake(1),destroy");
}

TEST(PluginJoint, PluginThatCannotOpenItsDriveIsAnOpenError) {
    EXPECT_EQ(error_of<JointOpenError>("plugin:" + kModes + ":fail"),
              "joint 'plugin:" + kModes + ":fail': plugin " + kModes +
                  " cannot open its joint: drive on node 9 does not answer");
    EXPECT_EQ(error_of<JointUriError>("plugin:" + kModes + ":badargs"),
              "joint 'plugin:" + kModes + ":badargs': plugin " + kModes +
                  ": arguments 'badargs' refused: node: 300 is out of range (allowed: 1..127)");
}

TEST(PluginJoint, TheEntryGetsTheModulesValues) {
    ModuleDescriptor d = m3();
    d.drive.scaling = {131072, 100, 0.25, -1, 1.27};
    try {
        make_joint("plugin:" + kModes + ":module", {3, d});
        ADD_FAILURE() << "no error";
    } catch (const JointOpenError& e) {
        EXPECT_NE(std::string(e.what()).find("K=3 name=m3 q=[-2.9,2.9] v=2 tau=11 cpr=131072 gear=100 offset=0.25 "
                                             "dir=-1 rated=1.27 host=1"),
                  std::string::npos)
            << e.what();
    }
}

}  // namespace
