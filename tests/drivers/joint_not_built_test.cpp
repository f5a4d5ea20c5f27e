// A scheme the factory knows but this program was built without: the registry of the factory
// alone (its sources without the drivers that register themselves), so the message is checked
// whatever drivers the daemon has.
#include <gtest/gtest.h>

#include <string>

#include "vdcbus/drivers/joint_factory.hpp"

namespace {

using namespace vdc::drv;

TEST(JointFactoryAlone, AKnownDriverThatIsNotBuiltSaysSo) {
    ASSERT_FALSE(joint_scheme_registered("cia402"));
    const vdc::ModuleDescriptor d;
    try {
        make_joint("cia402:can0:5", {1, d});
        ADD_FAILURE() << "no error";
    } catch (const JointUriError& e) {
        EXPECT_STREQ(e.what(), "joint 'cia402:can0:5': the cia402 driver is not built into this program (allowed: "
                               "sim:SHM_NAME, plugin:PATH.so[:ARGS], cia402:IFACE:NODE_ID)");
    }
    EXPECT_EQ(joint_uri_forms(), "sim:SHM_NAME, plugin:PATH.so[:ARGS], cia402:IFACE:NODE_ID");
    const std::string help = joint_uri_help();
    EXPECT_EQ(help,
              "  sim:SHM_NAME  vdc-sim-arm's shared memory /dev/shm/SHM_NAME, slot K-1 for module K\n"
              "  plugin:PATH.so[:ARGS]  a driver library with the C ABI of joint_plugin.h; ARGS (up to the end) go to "
              "the library\n"
              "  cia402:IFACE:NODE_ID  a CiA 402 drive on SocketCAN interface IFACE, CANopen node NODE_ID; options "
              ":key=value (docs/canopen.md) (not built into this program)\n");
}

}  // namespace
