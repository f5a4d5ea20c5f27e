// ModuleHost on real transports (label veth, needs root): three module nodes served by one
// real-time thread, each node's raw-Ethernet socket opened inside its own network namespace
// with NetnsScope, all joined to a bridge, as vdc-hil's shared host does. The master side is
// this test, built from EthTransport and the protocol library's master encoders; the joints
// are SimulatedJoints on a segment the test owns, so commanded torques, torque-off and brakes
// are read straight from shared memory.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "netns.hpp"
#include "sim_heartbeat.hpp"
#include "vdcbus/drivers/eth_transport.hpp"
#include "vdcbus/drivers/netns.hpp"
#include "vdcbus/drivers/shared_segment.hpp"
#include "vdcbus/drivers/simulated_joint.hpp"
#include "vdcbus/module_daemon/descriptor_identity.hpp"
#include "vdcbus/module_daemon/module_host.hpp"
#include "vdcbus/protocol/cyclic.hpp"
#include "vdcbus/protocol/ethernet.hpp"
#include "vdcbus/protocol/management.hpp"
#include "vdcbus/robot/robot_file.hpp"

using namespace vdc;
namespace p = vdc::proto;
using vdc::test::NetNs;

namespace {

constexpr int kModules = 3;

// A bridge in a namespace of its own, and one namespace per endpoint whose "vdcbus0" is a
// port of it: the HIL topology in miniature.
struct Bus {
    NetNs bridge_ns{"hb"};
    NetNs master_ns{"hm"};
    std::vector<std::unique_ptr<NetNs>> module_ns;
    Bus() {
        bridge_ns.run("link add br0 type bridge stp_state 0 mcast_snooping 0");
        bridge_ns.run("link set br0 up");
        attach(master_ns, "pm", "02:76:64:63:aa:00");
        for (int k = 1; k <= kModules; ++k) {
            module_ns.push_back(std::make_unique<NetNs>("h" + std::to_string(k)));
            attach(*module_ns.back(), "p" + std::to_string(k), "02:76:64:63:aa:0" + std::to_string(k));
        }
    }
    void attach(const NetNs& ns, const std::string& port, const std::string& mac) {
        vdc::test::add_veth(ns, "vdcbus0", mac, bridge_ns, port, "02:76:64:63:bb:0" + mac.substr(mac.size() - 1));
        bridge_ns.run("link set " + port + " master br0");
    }
};

struct Master {
    std::unique_ptr<drv::EthTransport> eth;
    p::ProtocolConfig cfg;
    std::array<std::uint8_t, 1600> tx{}, rx{};
    void send(const drv::MacAddress& dst, const p::Encoded& e) {
        ASSERT_TRUE(e.ok());
        const std::size_t len = std::max(e.length, p::kEthMinPayload);
        std::fill(tx.begin() + static_cast<std::ptrdiff_t>(e.length), tx.begin() + static_cast<std::ptrdiff_t>(len), 0);
        ASSERT_EQ(eth->send({dst, 0}, {tx.data(), len}), drv::Status::ok);
    }
    // Every message of `type` that arrives within `ms` (stops early once `want` are in).
    std::vector<std::pair<drv::MacAddress, std::vector<std::uint8_t>>> collect(p::MsgType type, int ms,
                                                                                std::size_t want) {
        std::vector<std::pair<drv::MacAddress, std::vector<std::uint8_t>>> got;
        const drv::MonoNs deadline = vdc::rt::now_ns() + ms * 1'000'000LL;
        drv::Received r;
        while (got.size() < want && eth->receive(rx, deadline, r) == drv::Status::ok) {
            const auto m = p::decode_message({rx.data(), r.length});
            if (m.ok() && m.value.header.type == type) got.push_back({r.source.mac, {rx.begin(), rx.begin() + static_cast<std::ptrdiff_t>(r.length)}});
        }
        return got;
    }
};

// What vdc-moduled's main does for one module, here for module k in namespace ns.
moduled::HostedNode make_node(const RobotDescription& robot, unsigned k, const std::string& shm, const std::string& ns,
                              unsigned watchdog_periods) {
    const ModuleDescriptor& d = robot.modules[k - 1];
    moduled::HostedNode h;
    h.name = d.name;
    h.module = k;
    h.descriptor_text = std::make_unique<const std::string>(moduled::descriptor_text(d));
    moduled::NodeIdentity id;
    id.name = p::fixed_text<32>(d.name.c_str());
    id.serial = p::fixed_text<16>(d.name.c_str());
    id.descriptor_text = {reinterpret_cast<const std::uint8_t*>(h.descriptor_text->data()), h.descriptor_text->size()};
    id.descriptor_hash = moduled::descriptor_hash(*h.descriptor_text);
    h.joint = std::make_unique<drv::SimulatedJoint>(shm, k - 1);
    drv::EthConfig ec;
    ec.interface = "vdcbus0";
    ec.ethertype = robot.protocol.ethertype;
    ec.group = robot.protocol.group_mac;
    ec.read_first = false;
    ec.kernel_timestamps = false;
    ec.rx_ring_frames = 64;
    {
        const drv::NetnsScope in(ns);
        h.transport = std::make_unique<drv::EthTransport>(ec);
    }
    moduled::NodeOptions nopt;
    nopt.controller = moduled::ControllerMode::torque;
    nopt.watchdog_periods = watchdog_periods;
    h.transitions = std::make_unique<rt::SpscRing<moduled::TransitionRecord>>(1024);
    h.node = std::make_unique<moduled::ModuleNode>(d, robot.control, id, nopt, *h.joint, h.transitions.get());
    h.master = drv::Address{robot.protocol.group_mac, 0};
    return h;
}

}  // namespace

// Start-up, cycles and one node closed while the others run on; their watchdogs then fire
// one by one, independently; the RT loop allocated nothing on the real sockets.
TEST(ModuleHostVeth, ThreeNodesOneThreadCloseOneOthersRunAndStopSafely) {
    ASSERT_EQ(::geteuid(), 0u) << "needs root (network namespaces, veth, bridge, AF_PACKET)";
    vdc::test::remove_stale_namespaces();
    Bus bus;
    const RobotDescription robot = replicate_module(load_robot_file(std::string(VDCBUS_SOURCE_DIR) + "/robots/demo6.yaml"), kModules);
    const std::string shm = "vdcmhtest" + std::to_string(::getpid());
    auto seg = drv::sim::SharedSegment::create(shm, kModules, 1e-3, drv::sim::ClockMode::realtime);
    seg.segment().header.running.store(1);
    const vdc::test::SimHeartbeat heartbeat(seg);

    // A watchdog of 20 periods at 1 kHz: the test thread is not real-time and must not trip
    // it by a scheduling gap while the cycles run; the watchdog is exercised at the end.
    std::vector<moduled::HostedNode> nodes;
    for (unsigned k = 1; k <= kModules; ++k) nodes.push_back(make_node(robot, k, shm, bus.module_ns[k - 1]->name(), 20));
    std::vector<drv::MacAddress> macs;
    for (const auto& n : nodes) macs.push_back(n.transport->local_address().mac);
    moduled::HostOptions hopt;
    hopt.min_payload = p::kEthMinPayload;
    hopt.max_wait_ns = 2'000'000;
    moduled::ModuleHost host(std::move(nodes), hopt);
    std::atomic<bool> stop{false};
    std::thread rt([&] { host.run(stop); });
    struct Join {
        std::atomic<bool>& stop;
        std::thread& t;
        ~Join() {
            stop.store(true);
            if (t.joinable()) t.join();
        }
    } join{stop, rt};

    Master m;
    m.cfg.profile = p::Profile::full32;
    m.eth = bus.master_ns.in([&] {
        drv::EthConfig ec;
        ec.interface = "vdcbus0";
        ec.group = robot.protocol.group_mac;
        return std::make_unique<drv::EthTransport>(ec);
    });
    const drv::MacAddress group = robot.protocol.group_mac;

    // Discovery: one reply per node, each from its own MAC.
    m.send(group, p::encode_discovery_request(m.tx, {0, 0, 1, {}}, p::Profile::full32));
    auto disc = m.collect(p::MsgType::discovery_reply, 1000, kModules);
    ASSERT_EQ(disc.size(), static_cast<std::size_t>(kModules));
    for (int k = 0; k < kModules; ++k)
        EXPECT_NE(std::find_if(disc.begin(), disc.end(), [&](const auto& d) { return d.first == macs[static_cast<std::size_t>(k)]; }),
                  disc.end())
            << "no DISCOVERY_REPLY from node " << k + 1;

    const std::uint16_t session = 0x3131;
    for (int k = 0; k < kModules; ++k) {
        p::Configure c;
        c.address = static_cast<std::uint8_t>(k + 1);
        c.profile = p::Profile::full32;
        c.session = session;
        c.cycle_rate_hz = 1000;
        m.send(macs[static_cast<std::size_t>(k)], p::encode_configure(m.tx, {0, 0, 1, {}}, p::Profile::full32, 0, c));
        auto st = m.collect(p::MsgType::status_report, 1000, 1);
        ASSERT_EQ(st.size(), 1u);
        EXPECT_EQ(p::decode_status_report(st[0].second).value.body.state, p::ModuleState::configured);
    }
    m.send(group, p::encode_state_command(m.tx, {0, session, 1, {}}, p::Profile::full32, p::kBroadcast,
                                         p::StateCommandCode::enable));
    auto en = m.collect(p::MsgType::status_report, 1000, kModules);
    ASSERT_EQ(en.size(), static_cast<std::size_t>(kModules));
    for (const auto& e : en) EXPECT_EQ(p::decode_status_report(e.second).value.body.state, p::ModuleState::enabled);

    // Torque-mode cycles: A to all → 3 replies; D carries τ_k = k + 0.25, each lands in its slot.
    const std::array<CommD, kModules> dv{CommD{1.25}, CommD{2.25}, CommD{3.25}};
    auto cycle = [&](std::uint32_t c, std::size_t expected) {
        m.send(group, p::encode_a_request(m.tx, m.cfg, {c, session, 2, {}}, 1, kModules));
        const auto a = m.collect(p::MsgType::a_reply, 100, expected);
        m.send(group, p::encode_d(m.tx, m.cfg, {c, session, 2, {}}, 1, dv));
        return a.size();
    };
    std::uint32_t c = 1;
    std::size_t complete = 0;
    for (; c <= 200; ++c) complete += cycle(c, kModules) == kModules;
    EXPECT_GE(complete, 198u) << "cycles with all three A replies";
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
    for (int k = 0; k < kModules; ++k) {
        EXPECT_EQ(seg.segment().slots[k].torque.load(), dv[static_cast<std::size_t>(k)].projection_torque) << "node " << k + 1;
        EXPECT_EQ(seg.segment().slots[k].enabled.load(), 1u);
    }

    // Close node 2: it stops answering and its joint is safe at once; 1 and 3 go on.
    host.request_close(1);
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
    EXPECT_FALSE(host.is_open(1));
    EXPECT_EQ(seg.segment().slots[1].enabled.load(), 0u);
    EXPECT_EQ(seg.segment().slots[1].brake.load(), 1u);
    std::size_t two = 0;
    for (std::uint32_t end = c + 100; c < end; ++c) two += cycle(c, 2) == 2;
    EXPECT_GE(two, 98u) << "cycles with both remaining A replies";
    EXPECT_EQ(seg.segment().slots[0].enabled.load(), 1u);
    EXPECT_EQ(seg.segment().slots[2].enabled.load(), 1u);

    // The master falls silent: each remaining node's watchdog fires on its own (20 periods).
    auto faults = m.collect(p::MsgType::status_report, 1000, 2);
    ASSERT_EQ(faults.size(), 2u) << "fault reports of nodes 1 and 3";
    for (const auto& f : faults) {
        const auto r = p::decode_status_report(f.second).value.body;
        EXPECT_EQ(r.reason, p::ReportReason::fault_raised);
        EXPECT_NE(r.fault_bits & p::fault::cycle_watchdog, 0u);
        EXPECT_NE(f.first, macs[1]) << "the closed node must not answer";
    }
    for (int k : {0, 2}) {
        EXPECT_EQ(seg.segment().slots[k].enabled.load(), 0u) << "node " << k + 1;
        EXPECT_EQ(seg.segment().slots[k].brake.load(), 1u) << "node " << k + 1;
    }

    stop.store(true);
    rt.join();
    EXPECT_EQ(host.counters().closed_nodes, 1u);
    EXPECT_GE(host.counters().frames, static_cast<std::uint64_t>(3 * 2 * 200));
    // The whole RT loop, start-up to stop, on real sockets: not one heap allocation.
    EXPECT_EQ(host.counters().rt_allocations, 0u);
    EXPECT_EQ(host.node(1).node->counters().a_replies, host.node(1).node->counters().a_requests);
    EXPECT_EQ(host.node(0).node->counters().watchdog_trips, 1u);
}
