// make_joint: the scheme registry (a driver registered from its own .cpp, as this file does),
// sim: on a segment this test owns (slot K-1), and the errors for unknown, absent and
// malformed URIs.
#include <gtest/gtest.h>
#include <unistd.h>

#include <string>

#include "vdcbus/drivers/joint_factory.hpp"
#include "vdcbus/drivers/joint_fault_text.hpp"
#include "vdcbus/drivers/shared_segment.hpp"
#include "vdcbus/robot/robot_file.hpp"
#include "vdcbus/rt/clock.hpp"

namespace {

using namespace vdc;
using namespace vdc::drv;

const RobotDescription& demo6() {
    static const RobotDescription r = load_robot_file(std::string(VDCBUS_SOURCE_DIR) + "/robots/demo6.yaml");
    return r;
}

// A driver of this test, registered the way a driver's .cpp registers itself.
struct Recorded {
    std::string args;
    unsigned module = 0;
    std::string name;
    double torque_limit = 0;
};
Recorded last_made;

class NullJoint final : public JointHardware {
public:
    bool read(JointReading&) noexcept override { return false; }
    bool command_torque(double) noexcept override { return false; }
    bool enable() noexcept override { return false; }
    void disable() noexcept override {}
    void set_brake(bool) noexcept override {}
    FaultBits faults() const noexcept override { return fault::drive_internal; }
    void clear_faults() noexcept override {}
};

std::unique_ptr<JointHardware> make_test_joint(std::string_view args, const JointContext& c) {
    if (args == "refuse") throw JointUriError("testdrv: 'refuse' is not an argument (allowed: anything else)");
    if (args == "offline") throw JointOpenError("testdrv: the drive does not answer");
    last_made = {std::string(args), c.module, c.descriptor.name, c.descriptor.limits.torque};
    return std::make_unique<NullJoint>();
}

const bool registered = register_joint_scheme("testdrv", &make_test_joint);

// The message of the JointUriError make_joint throws for `uri` ("" if none).
std::string uri_error(const std::string& uri, unsigned k = 1) {
    try {
        make_joint(uri, {k, demo6().modules[k - 1]});
    } catch (const JointUriError& e) {
        return e.what();
    } catch (const std::exception& e) {
        return std::string("not a JointUriError: ") + e.what();
    }
    return "";
}

TEST(JointFactory, ADriverRegistersItselfFromItsOwnFile) {
    EXPECT_TRUE(registered);
    EXPECT_TRUE(joint_scheme_registered("testdrv"));
    EXPECT_TRUE(joint_scheme_registered("sim"));
    EXPECT_TRUE(joint_scheme_registered("plugin"));
    const auto j = make_joint("testdrv:bus3:node=7", {4, demo6().modules[3]});
    ASSERT_NE(j, nullptr);
    EXPECT_EQ(j->faults(), fault::drive_internal);
    EXPECT_EQ(last_made.args, "bus3:node=7");
    EXPECT_EQ(last_made.module, 4u);
    EXPECT_EQ(last_made.name, "m4");
    EXPECT_EQ(last_made.torque_limit, 11.0);
    // Taken names and malformed ones are refused; the first registration stays.
    EXPECT_FALSE(register_joint_scheme("testdrv", &make_test_joint));
    EXPECT_FALSE(register_joint_scheme("sim", &make_test_joint));
    EXPECT_FALSE(register_joint_scheme("9lives", &make_test_joint));
    EXPECT_FALSE(register_joint_scheme("emptyfactory", JointFactory{}));
    EXPECT_FALSE(joint_scheme_registered("emptyfactory"));
    // It is listed as a form, after the known ones.
    EXPECT_EQ(joint_uri_forms(), "sim:SHM_NAME, plugin:PATH.so[:ARGS], cia402:IFACE:NODE_ID, testdrv:...");
    EXPECT_NE(joint_uri_help().find("  testdrv:...  a driver built into this program\n"), std::string::npos);
}

TEST(JointFactory, DriverErrorsNameTheUri) {
    EXPECT_EQ(uri_error("testdrv:refuse"),
              "joint 'testdrv:refuse': testdrv: 'refuse' is not an argument (allowed: anything else)");
    try {
        make_joint("testdrv:offline", {1, demo6().modules[0]});
        ADD_FAILURE() << "no error";
    } catch (const JointOpenError& e) {
        EXPECT_STREQ(e.what(), "joint 'testdrv:offline': testdrv: the drive does not answer");
    }
}

TEST(JointFactory, UnknownOrMissingSchemeListsTheForms) {
    const std::string forms = "(allowed: sim:SHM_NAME, plugin:PATH.so[:ARGS], cia402:IFACE:NODE_ID, testdrv:...)";
    EXPECT_EQ(uri_error("ethercat:eth0:1"), "joint 'ethercat:eth0:1': unknown scheme 'ethercat' " + forms);
    EXPECT_EQ(uri_error("arm0"), "joint 'arm0': no scheme (a URI is SCHEME:ARGUMENTS) " + forms);
    EXPECT_EQ(uri_error(""), "joint '': no scheme (a URI is SCHEME:ARGUMENTS) " + forms);
}

TEST(JointFactory, SimArgumentErrors) {
    EXPECT_EQ(uri_error("sim:"), "joint 'sim:': sim: needs the simulator's shared-memory name (sim:SHM_NAME)");
    EXPECT_NE(uri_error("sim:/dev/shm/arm").find("contains '/'"), std::string::npos);
}

TEST(JointFactory, SimOpensSlotKMinus1) {
    const std::string shm = "vdc-joint-factory-" + std::to_string(::getpid());
    auto seg = sim::SharedSegment::create(shm, 6, 1e-3, sim::ClockMode::realtime);
    auto& h = seg.segment().header;
    h.running.store(1);
    h.heartbeat_ns.store(rt::now_ns());  // fresh for a second: far longer than this test
    const auto j = make_joint("sim:" + shm, {3, demo6().modules[2]});
    ASSERT_NE(j, nullptr);
    EXPECT_EQ(seg.segment().slots[2].client_pid.load(), static_cast<std::uint32_t>(::getpid()));
    ASSERT_TRUE(j->enable());
    ASSERT_TRUE(j->command_torque(0.75));
    EXPECT_EQ(seg.segment().slots[2].enabled.load(), 1u);
    EXPECT_EQ(seg.segment().slots[2].torque.load(), 0.75);
    for (unsigned s : {0u, 1u, 3u, 4u, 5u}) {
        EXPECT_EQ(seg.segment().slots[s].enabled.load(), 0u) << s;
        EXPECT_EQ(seg.segment().slots[s].client_pid.load(), 0u) << s;
    }
    // Module 7 of a 6-module segment, and a segment that is not there: the hardware cannot be
    // opened (not a bad URI).
    try {
        make_joint("sim:" + shm, {7, demo6().modules[0]});
        ADD_FAILURE() << "no error";
    } catch (const JointOpenError& e) {
        EXPECT_NE(std::string(e.what()).find("joint 'sim:" + shm + "': module index 6 is outside 0..5"),
                  std::string::npos)
            << e.what();
    }
    EXPECT_THROW(make_joint("sim:vdc-no-such-segment", {1, demo6().modules[0]}), JointOpenError);
}

// The names the daemon's report gives a joint's own fault bits, one per fault:: constant.
TEST(JointFaultText, NamesEveryBit) {
    EXPECT_EQ(joint_fault_text(fault::none), "none");
    EXPECT_EQ(joint_fault_text(fault::encoder), "encoder");
    EXPECT_EQ(joint_fault_text(fault::communication), "communication");
    EXPECT_EQ(joint_fault_text(fault::over_current | fault::drive_internal), "over_current|drive_internal");
    EXPECT_EQ(joint_fault_text(fault::missed_command | fault::position_limit | fault::over_temperature),
              "over_temperature|position_limit|missed_command");
    EXPECT_EQ(joint_fault_text(1u << 9), "bit9");
}

}  // namespace
