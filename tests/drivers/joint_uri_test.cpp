// The text of joint URIs: scheme and arguments, sim: and plugin: arguments (pure).
#include <gtest/gtest.h>

#include "vdcbus/drivers/joint_error.hpp"
#include "vdcbus/drivers/joint_uri.hpp"

namespace {

using namespace vdc::drv;

TEST(JointUri, SplitsAtTheFirstColon) {
    const JointUri u = split_joint_uri("plugin:/opt/lib/libx.so:a=1,b=2:c");
    EXPECT_EQ(u.scheme, "plugin");
    EXPECT_EQ(u.args, "/opt/lib/libx.so:a=1,b=2:c");
    const JointUri c = split_joint_uri("cia402:can0:5");
    EXPECT_EQ(c.scheme, "cia402");
    EXPECT_EQ(c.args, "can0:5");
    EXPECT_EQ(split_joint_uri("sim:").args, "");
}

TEST(JointUri, RefusesMissingOrMalformedSchemes) {
    for (const char* bad : {"arm0", "", ":arm0", "9sim:x", "s im:x", "sim/x:y"}) {
        EXPECT_THROW(split_joint_uri(bad), JointUriError) << bad;
    }
    EXPECT_TRUE(valid_joint_scheme("cia402"));
    EXPECT_TRUE(valid_joint_scheme("my-drive.v2+can"));
    EXPECT_FALSE(valid_joint_scheme("2drive"));
    EXPECT_FALSE(valid_joint_scheme("a_b"));
}

TEST(JointUri, SimArgumentsAreAShmName) {
    EXPECT_EQ(parse_sim_args("vdc-sim-arm"), "vdc-sim-arm");
    EXPECT_THROW(parse_sim_args(""), JointUriError);
    EXPECT_THROW(parse_sim_args("/dev/shm/arm"), JointUriError);
    EXPECT_THROW(parse_sim_args(std::string(256, 'a')), JointUriError);
    EXPECT_EQ(parse_sim_args(std::string(255, 'a')).size(), 255u);
}

TEST(JointUri, PluginArgumentsArePathThenArgs) {
    const PluginArgs a = parse_plugin_args("libvdc_joint_example.so:inertia=0.01,stiffness=0");
    EXPECT_EQ(a.path, "libvdc_joint_example.so");
    EXPECT_EQ(a.args, "inertia=0.01,stiffness=0");
    const PluginArgs b = parse_plugin_args("./lib.so");
    EXPECT_EQ(b.path, "./lib.so");
    EXPECT_EQ(b.args, "");
    EXPECT_EQ(parse_plugin_args("lib.so:").args, "");
    EXPECT_EQ(parse_plugin_args("lib.so:x:y").args, "x:y");
    EXPECT_THROW(parse_plugin_args(""), JointUriError);
    EXPECT_THROW(parse_plugin_args(":a=1"), JointUriError);
}

}  // namespace
