// vdc-moduled driving a plugin joint (label veth, needs root): the real binary on a veth pair
// with --joint plugin:libvdc_joint_example.so:ARGS answers DISCOVERY, is configured and
// enabled, and in 20 torque-mode cycles its A replies carry exactly the positions and
// velocities of the plugin's model under the torque D carried; SIGTERM → exit 0, and the JSON
// has the last position read.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <span>
#include <string>
#include <thread>
#include <vector>

#include "cycle_driver.hpp"
#include "daemon_process.hpp"
#include "vdcbus/drivers/eth_transport.hpp"
#include "vdcbus/protocol/cyclic.hpp"
#include "vdcbus/protocol/ethernet.hpp"
#include "vdcbus/protocol/management.hpp"
#include "vdcbus/rt/clock.hpp"

using namespace vdc;
namespace p = vdc::proto;

namespace {

using test::Bus;
using test::Daemon;

// Veth pairs named vdcpj<pid><tag>a/b.
struct VethPair : test::VethPair {
    explicit VethPair(const std::string& tag = "") : test::VethPair("vdcpj", tag) {}
};

}  // namespace

TEST(PluginDaemonVeth, DiscoverConfigureAndDriveThePluginJoint) {
    if (::geteuid() != 0) GTEST_FAIL() << "needs root (veth pair, AF_PACKET)";
    VethPair veth;
    ASSERT_TRUE(veth.ok) << "cannot create veth pair " << veth.a << "/" << veth.b;
    const std::string json = "/tmp/vdc-plugin-daemon-" + std::to_string(::getpid()) + ".json";
    // J = 0.01 kg·m², no spring, no damping, 1 ms per command: 0.5 N·m is 50 rad/s². The
    // daemon's shipped watchdog (50 periods): after the checked cycles a CycleDriver goes on
    // at the configured 1 kHz, as a master would, until the daemon is stopped.
    Daemon d({VDC_MODULED_BIN, "--interface", veth.a, "--robot", std::string(VDCBUS_SOURCE_DIR) + "/robots/demo6.yaml",
              "--module", "1", "--joint", "plugin:libvdc_joint_example.so:inertia=0.01,stiffness=0,damping=0,dt=0.001",
              "--controller", "torque", "--priority", "0", "--json", json});
    ASSERT_GT(d.pid, 0);
    drv::EthConfig ec;
    ec.interface = veth.b;
    ec.group = p::ProtocolConfig{}.group_mac;
    Bus bus(ec);
    const drv::MacAddress group = *ec.group;

    drv::Address module{};
    std::span<const std::uint8_t> reply;
    for (int i = 0; i < 50 && reply.empty(); ++i) {  // retried while the daemon starts up
        bus.send(group, p::encode_discovery_request(bus.tx, {0, 0, 1, {}}, p::Profile::full32));
        reply = bus.wait_for(p::MsgType::discovery_reply, 100, &module);
    }
    ASSERT_FALSE(reply.empty()) << "no DISCOVERY_REPLY from vdc-moduled with a plugin joint";
    const auto disc = p::decode_discovery_reply(reply);
    ASSERT_TRUE(disc.ok());
    EXPECT_EQ(std::string(disc.value.body.name.data(), p::fixed_text_length(disc.value.body.name)), "m1");
    EXPECT_EQ(disc.value.body.state, p::ModuleState::unconfigured);

    const std::uint16_t session = 0x4747;
    p::Configure c;
    c.address = 1;
    c.profile = p::Profile::full32;
    c.session = session;
    c.cycle_rate_hz = 1000;
    bus.send(module.mac, p::encode_configure(bus.tx, {0, 0, 1, {}}, p::Profile::full32, 0, c));
    reply = bus.wait_for(p::MsgType::status_report, 1000);
    ASSERT_FALSE(reply.empty());
    EXPECT_EQ(p::decode_status_report(reply).value.body.state, p::ModuleState::configured);
    bus.send(group, p::encode_state_command(bus.tx, {0, session, 1, {}}, p::Profile::full32, 1,
                                           p::StateCommandCode::enable));
    reply = bus.wait_for(p::MsgType::status_report, 1000);
    ASSERT_FALSE(reply.empty());
    ASSERT_EQ(p::decode_status_report(reply).value.body.state, p::ModuleState::enabled);

    // Cycle k reads the state after k-1 commands; the first command still meets the brake
    // (released with the first torque), so f = k-2 free steps: v = 0.05·f, q = 2.5e-5·f(f+1).
    for (std::uint32_t k = 1; k <= 20; ++k) {
        bus.send(group, p::encode_a_request(bus.tx, bus.cfg, {k, session, 2, {}}, 1, 1));
        const auto a = bus.wait_for(p::MsgType::a_reply, 1000);
        ASSERT_FALSE(a.empty()) << "no A_REPLY in cycle " << k;
        const auto ar = p::decode_a_reply(a, bus.cfg);
        ASSERT_TRUE(ar.ok());
        const double f = k >= 2 ? k - 2.0 : 0.0;
        const double q = 2.5e-5 * f * (f + 1), v = 0.05 * f;
        EXPECT_NEAR(ar.value.value.joint_position, q, 1e-7 * (1 + q)) << "cycle " << k;  // float32 on the wire
        ASSERT_TRUE(ar.value.value.has_joint_velocity);
        EXPECT_NEAR(ar.value.value.joint_velocity, v, 1e-7 * (1 + v)) << "cycle " << k;
        const CommD dv{0.5};
        bus.send(group, p::encode_d(bus.tx, bus.cfg, {k, session, 2, {}}, 1, std::span<const CommD>(&dv, 1)));
    }
    // Zero torque from here on: no damping, so the joint keeps the speed of 19 free steps.
    test::CycleDriver master(ec, session, 1, {CommD{0.0}}, 21);
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    const std::uint64_t more = master.stop() - 21;
    EXPECT_TRUE(master.realtime()) << "the cycle driver did not get SCHED_FIFO";
    EXPECT_GE(master.answered(), more * 9 / 10) << "of " << more << " cycles";
    EXPECT_EQ(d.stop(), 0);
    std::ifstream in(json);
    ASSERT_TRUE(in) << json;
    const auto j = nlohmann::json::parse(in);
    EXPECT_EQ(j["state"], "enabled");
    EXPECT_EQ(j["counters"]["watchdog_trips"], 0);
    EXPECT_EQ(j["counters"]["torque_commands"], 20 + more);
    EXPECT_EQ(j["counters"]["hardware_faults"], 0);
    EXPECT_NEAR(j["joint"]["velocity"].get<double>(), 0.05 * 19, 1e-12);
    std::remove(json.c_str());
}
