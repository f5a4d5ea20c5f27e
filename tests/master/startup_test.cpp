// The chain's assembly (master/startup.hpp) on a bus that fixes addresses (CAN: a module's
// address is its node id) and on one that does not (Ethernet: the master assigns them).
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "vdcbus/master/startup.hpp"
#include "vdcbus/robot/robot_file.hpp"

using namespace vdc;
using namespace vdc::master;

namespace {

// The first three modules of demo6, as discovery found them: `nodes[k]` is what module k+1
// answered discovery with (its CAN node id, or 0 on Ethernet), listed in `order`.
std::vector<ModuleInfo> found(const RobotDescription& robot, const std::vector<int>& order,
                              const std::vector<std::uint8_t>& nodes) {
    std::vector<ModuleInfo> v;
    for (const int k : order) {
        ModuleInfo m;
        m.name = robot.modules[static_cast<std::size_t>(k)].name;
        m.descriptor = robot.modules[static_cast<std::size_t>(k)];
        m.bus_address = nodes[static_cast<std::size_t>(k)];
        m.station = drv::Address{{}, nodes[static_cast<std::size_t>(k)]};
        v.push_back(m);
    }
    return v;
}

RobotDescription three() {
    RobotDescription r = load_robot_file(std::string(VDCBUS_SOURCE_DIR) + "/robots/demo6.yaml");
    r.modules.resize(3);
    return r;
}

}  // namespace

// Without a robot file, CAN orders the chain by node id (the names say nothing there); with
// node ids 1..n every module keeps its node as its address.
TEST(Assemble, OnCanTheChainIsOrderedByNodeId) {
    const RobotDescription r = three();
    std::vector<ModuleInfo> m = found(r, {2, 0, 1}, {1, 2, 3});
    assemble(m, std::nullopt, true);
    ASSERT_EQ(m.size(), 3u);
    for (std::size_t k = 0; k < 3; ++k) {
        EXPECT_EQ(m[k].name, r.modules[k].name);
        EXPECT_EQ(m[k].address, k + 1);
        EXPECT_EQ(m[k].bus_address, m[k].address);
    }
}

// A node id that is not the module's position is refused before anything is configured, with
// the node id to set (here the robot file puts m2 second, but it answered as node 3).
TEST(Assemble, OnCanANodeIdOffItsPositionIsRefusedNamingTheIdToSet) {
    const RobotDescription r = three();
    std::vector<ModuleInfo> m = found(r, {0, 1, 2}, {1, 3, 2});
    try {
        assemble(m, r, true);
        FAIL() << "accepted node 3 at position 2";
    } catch (const MasterError& e) {
        const std::string what = e.what();
        EXPECT_EQ(e.exit_code(), 1);
        EXPECT_NE(what.find("module " + r.modules[1].name), std::string::npos) << what;
        EXPECT_NE(what.find("CAN node id 3"), std::string::npos) << what;
        EXPECT_NE(what.find("--node-id 2"), std::string::npos) << what;
    }
    // A gap (nodes 1 and 3 of two modules) is refused the same way.
    std::vector<ModuleInfo> gap = found(r, {0, 1}, {1, 3, 0});
    EXPECT_THROW(assemble(gap, std::nullopt, true), MasterError);
}

// On Ethernet the address a module answered with (a leftover of an earlier master) is not its
// position: the master orders by name and assigns 1..n.
TEST(Assemble, OnEthernetTheMasterAssignsTheAddresses) {
    const RobotDescription r = three();
    std::vector<ModuleInfo> m = found(r, {2, 0, 1}, {7, 0, 3});
    assemble(m, std::nullopt, false);
    for (std::size_t k = 0; k < 3; ++k) {
        EXPECT_EQ(m[k].name, r.modules[k].name);
        EXPECT_EQ(m[k].address, k + 1);
    }
}
