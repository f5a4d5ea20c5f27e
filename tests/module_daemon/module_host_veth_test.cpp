// ModuleHost on real transports (label veth, needs root): three module nodes served by one
// real-time thread, each node's raw-Ethernet socket opened inside its own network namespace
// with NetnsScope, all joined to a bridge, as vdc-hil's shared host does. The master side is
// this test, built from EthTransport and the protocol library's master encoders; the joints
// are SimulatedJoints on a segment the test owns, so commanded torques, torque-off and brakes
// are read straight from shared memory.
#include <gtest/gtest.h>
#include <sys/eventfd.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <memory>
#include <stdexcept>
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
#include "vdcbus/module_daemon/node_recipe.hpp"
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
    explicit Bus(int modules = kModules) {
        bridge_ns.run("link add br0 type bridge stp_state 0 mcast_snooping 0");
        bridge_ns.run("link set br0 up");
        attach(master_ns, "pm", "02:76:64:63:aa:00");
        for (int k = 1; k <= modules; ++k) {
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
    h.recipe.gains = robot.control;
    h.recipe.options.controller = moduled::ControllerMode::torque;
    h.recipe.options.watchdog_periods = watchdog_periods;
    h.recipe.serial = d.name;
    h.transitions = std::make_unique<rt::SpscRing<moduled::TransitionRecord>>(1024);
    moduled::NodeParts parts = moduled::build_node(d, h.recipe, h.recipe.serial, *h.joint, h.transitions.get());
    h.descriptor_text = std::move(parts.descriptor_text);
    h.node = std::move(parts.node);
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

namespace {

std::string text_of(const std::array<char, 16>& a) { return std::string(a.data(), p::fixed_text_length(a)); }

// Two nodes on one host thread, both discovered, configured (addresses 1, 2) and enabled in
// torque mode, with a master on the bus: the start of the hot-swap tests.
struct TwoNodes {
    static constexpr int n = 2;
    static constexpr std::uint16_t session = 0x4242;
    Bus bus{n};
    RobotDescription robot =
        replicate_module(load_robot_file(std::string(VDCBUS_SOURCE_DIR) + "/robots/demo6.yaml"), n);
    std::string shm = "vdcmhswap" + std::to_string(::getpid());
    drv::sim::SharedSegment seg = drv::sim::SharedSegment::create(shm, n, 1e-3, drv::sim::ClockMode::realtime);
    std::unique_ptr<vdc::test::SimHeartbeat> heartbeat;
    std::vector<drv::MacAddress> macs;
    std::unique_ptr<moduled::ModuleHost> host;
    std::atomic<bool> stop{false};
    std::thread rt;
    Master m;
    drv::MacAddress group = robot.protocol.group_mac;
    std::uint32_t cycle_no = 1;
    const std::array<CommD, n> dv{CommD{1.25}, CommD{2.25}};

    TwoNodes() {
        seg.segment().header.running.store(1);
        heartbeat = std::make_unique<vdc::test::SimHeartbeat>(seg);
        // 200 periods: the test thread is not real-time, and the swap tests pause the cycles
        // for discovery and descriptor reads of the spare while node 1 stays enabled.
        std::vector<moduled::HostedNode> nodes;
        for (unsigned k = 1; k <= n; ++k) nodes.push_back(make_node(robot, k, shm, bus.module_ns[k - 1]->name(), 200));
        for (const auto& h : nodes) macs.push_back(h.transport->local_address().mac);
        moduled::HostOptions hopt;
        hopt.min_payload = p::kEthMinPayload;
        hopt.max_wait_ns = 2'000'000;
        host = std::make_unique<moduled::ModuleHost>(std::move(nodes), hopt);
        rt = std::thread([this] { host->run(stop); });
        m.cfg.profile = p::Profile::full32;
        m.eth = bus.master_ns.in([&] {
            drv::EthConfig ec;
            ec.interface = "vdcbus0";
            ec.group = robot.protocol.group_mac;
            return std::make_unique<drv::EthTransport>(ec);
        });
    }
    ~TwoNodes() { join(); }
    void join() {
        stop.store(true);
        if (rt.joinable()) rt.join();
    }

    // DISCOVERY to the group: the replies by source MAC.
    std::vector<std::pair<drv::MacAddress, p::Management<p::DiscoveryReply>>> discover(std::size_t want) {
        m.send(group, p::encode_discovery_request(m.tx, {0, 0, 1, {}}, p::Profile::full32));
        std::vector<std::pair<drv::MacAddress, p::Management<p::DiscoveryReply>>> out;
        for (auto& [mac, bytes] : m.collect(p::MsgType::discovery_reply, 500, want)) {
            const auto d = p::decode_discovery_reply(bytes);
            EXPECT_TRUE(d.ok());
            out.push_back({mac, d.value});
        }
        return out;
    }
    const p::Management<p::DiscoveryReply>* reply_from(
        const std::vector<std::pair<drv::MacAddress, p::Management<p::DiscoveryReply>>>& replies, std::size_t node) {
        for (const auto& r : replies)
            if (r.first == macs[node]) return &r.second;
        return nullptr;
    }
    // The whole descriptor text of one node, read in 200-byte chunks (unicast to its MAC).
    std::string read_descriptor(std::size_t node) {
        std::string got;
        for (std::uint32_t total = 1; got.size() < total;) {
            m.send(macs[node], p::encode_descriptor_read_request(m.tx, {0, 0, 1, {}}, p::Profile::full32, 0,
                                                                 {static_cast<std::uint32_t>(got.size()), 200}));
            const auto r = m.collect(p::MsgType::descriptor_read_reply, 500, 1);
            if (r.size() != 1 || r[0].first != macs[node]) return "no reply at offset " + std::to_string(got.size());
            const auto d = p::decode_descriptor_read_reply(r[0].second);
            if (!d.ok() || d.value.body.offset != got.size() || d.value.body.chunk.empty()) return "bad reply";
            total = d.value.body.total_length;
            got.append(reinterpret_cast<const char*>(d.value.body.chunk.data()), d.value.body.chunk.size());
        }
        return got;
    }
    p::ModuleState configure(std::size_t node) {
        p::Configure c;
        c.address = static_cast<std::uint8_t>(node + 1);
        c.profile = p::Profile::full32;
        c.session = session;
        c.cycle_rate_hz = 1000;
        m.send(macs[node], p::encode_configure(m.tx, {0, 0, 1, {}}, p::Profile::full32, 0, c));
        const auto st = m.collect(p::MsgType::status_report, 1000, 1);
        return st.size() == 1 ? p::decode_status_report(st[0].second).value.body.state : p::ModuleState::fault;
    }
    // ENABLE to `address` (broadcast: every configured node); the states reported.
    std::vector<p::ModuleState> enable(std::uint8_t address, std::size_t want) {
        m.send(group, p::encode_state_command(m.tx, {0, session, 1, {}}, p::Profile::full32, address,
                                             p::StateCommandCode::enable));
        std::vector<p::ModuleState> out;
        for (const auto& e : m.collect(p::MsgType::status_report, 1000, want))
            out.push_back(p::decode_status_report(e.second).value.body.state);
        return out;
    }
    // One torque-mode cycle; the MACs the A replies came from (waits for `want` at most 20 ms).
    std::vector<drv::MacAddress> cycle(std::size_t want) {
        const std::uint32_t c = cycle_no++;
        m.send(group, p::encode_a_request(m.tx, m.cfg, {c, session, 2, {}}, 1, n));
        std::vector<drv::MacAddress> from;
        for (const auto& a : m.collect(p::MsgType::a_reply, 20, want)) from.push_back(a.first);
        m.send(group, p::encode_d(m.tx, m.cfg, {c, session, 2, {}}, 1, dv));
        return from;
    }
    void bring_up() {
        ASSERT_EQ(discover(n).size(), static_cast<std::size_t>(n));
        for (std::size_t k = 0; k < n; ++k) ASSERT_EQ(configure(k), p::ModuleState::configured) << "node " << k + 1;
        const auto en = enable(p::kBroadcast, n);
        ASSERT_EQ(en.size(), static_cast<std::size_t>(n));
        for (const auto s : en) ASSERT_EQ(s, p::ModuleState::enabled);
    }
    // Cycle until the RT thread has swapped in `count` spares for node i (at most ~2 s).
    bool wait_replaced(std::size_t i, std::uint32_t count) {
        for (int k = 0; k < 100 && host->replacements(i) < count; ++k) cycle(n);
        return host->replacements(i) == count;
    }
};

}  // namespace

// Node 2 is swapped for a spare with another link length while node 1 runs on: the spare is a
// new module at that place (new serial, unconfigured, its own descriptor) that the master can
// configure and enable; node 1 never notices; the RT loop allocates nothing across the swap.
TEST(ModuleHostVeth, ReplaceNodeTwoWithAnIncompatibleSpareNodeOneRunsOn) {
    ASSERT_EQ(::geteuid(), 0u) << "needs root (network namespaces, veth, bridge, AF_PACKET)";
    vdc::test::remove_stale_namespaces();
    TwoNodes t;
    t.bring_up();
    if (::testing::Test::HasFatalFailure()) return;
    auto& slots = t.seg.segment().slots;
    std::size_t both = 0;
    for (int k = 0; k < 100; ++k) both += t.cycle(2).size() == 2;
    EXPECT_GE(both, 98u);
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
    ASSERT_EQ(slots[1].torque.load(), 2.25);
    ASSERT_EQ(slots[1].enabled.load(), 1u);

    // The spare's distal link is 5 cm longer: not the module the master configured.
    ModuleDescriptor spare = t.robot.modules[1];
    spare.tip_frame.p.z() += 0.05;
    const std::string spare_text = moduled::descriptor_text(spare);
    ASSERT_NE(spare_text, moduled::descriptor_text(t.robot.modules[1]));
    EXPECT_EQ(t.host->request_replace(1, spare), "m2-r1");
    EXPECT_THROW(t.host->request_replace(2, spare), std::out_of_range);
    ASSERT_TRUE(t.wait_replaced(1, 1)) << "the RT thread did not swap the spare in";
    EXPECT_TRUE(t.host->is_open(1));
    // The module taken out is off and braked; node 1 still drives its joint.
    EXPECT_EQ(slots[1].enabled.load(), 0u);
    EXPECT_EQ(slots[1].brake.load(), 1u);
    EXPECT_EQ(slots[1].torque.load(), 0.0);
    EXPECT_EQ(slots[0].enabled.load(), 1u);

    // Cycles go on with node 1 alone: the spare (state boot) ignores A and D.
    std::size_t one = 0, from_spare = 0;
    for (int k = 0; k < 20; ++k) {
        const auto from = t.cycle(2);
        one += from.size() == 1 && from[0] == t.macs[0];
        from_spare += static_cast<std::size_t>(std::count(from.begin(), from.end(), t.macs[1]));
    }
    EXPECT_GE(one, 19u);
    EXPECT_EQ(from_spare, 0u);
    EXPECT_EQ(slots[0].torque.load(), 1.25);

    // DISCOVERY: the spare answers as a new module; node 1 as what it was, enabled.
    const auto disc = t.discover(2);
    ASSERT_EQ(disc.size(), 2u);
    const auto* d2 = t.reply_from(disc, 1);
    const auto* d1 = t.reply_from(disc, 0);
    ASSERT_NE(d2, nullptr);
    ASSERT_NE(d1, nullptr);
    EXPECT_EQ(text_of(d2->body.serial), "m2-r1");
    EXPECT_EQ(d2->body.state, p::ModuleState::unconfigured);
    EXPECT_EQ(d2->header.address, p::kUnconfigured);
    EXPECT_EQ(d2->body.descriptor_length, spare_text.size());
    EXPECT_EQ(d2->body.descriptor_hash, moduled::descriptor_hash(spare_text));
    EXPECT_EQ(text_of(d1->body.serial), "m1");
    EXPECT_EQ(d1->body.state, p::ModuleState::enabled);
    EXPECT_EQ(d1->header.address, 1);
    EXPECT_EQ(d1->body.descriptor_hash, moduled::descriptor_hash(moduled::descriptor_text(t.robot.modules[0])));
    // A descriptor read of the spare returns the spare's text, which gives the spare back.
    const std::string read = t.read_descriptor(1);
    EXPECT_EQ(read, spare_text);
    EXPECT_EQ(parse_module_yaml(read, "descriptor read").tip_frame.p.z(), spare.tip_frame.p.z());

    // The master takes the spare in like any new module: CONFIGURE, ENABLE, cycles.
    EXPECT_EQ(t.configure(1), p::ModuleState::configured);
    const auto en = t.enable(2, 1);
    ASSERT_EQ(en.size(), 1u);
    EXPECT_EQ(en[0], p::ModuleState::enabled);
    both = 0;
    for (int k = 0; k < 50; ++k) both += t.cycle(2).size() == 2;
    EXPECT_GE(both, 48u);
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
    EXPECT_EQ(slots[1].torque.load(), 2.25);
    EXPECT_EQ(slots[1].enabled.load(), 1u);
    EXPECT_EQ(slots[0].enabled.load(), 1u);

    // The log of node 2 says what happened, in order; node 1's shows no change since ENABLE.
    std::vector<moduled::TransitionRecord> log2, log1;
    moduled::TransitionRecord r;
    while (t.host->node(1).transitions->pop(r)) log2.push_back(r);
    while (t.host->node(0).transitions->pop(r)) log1.push_back(r);
    const auto swap = std::find_if(log2.begin(), log2.end(),
                                   [](const auto& x) { return x.kind == moduled::RecordKind::replaced; });
    ASSERT_NE(swap, log2.end());
    EXPECT_EQ(text_of(swap->serial), "m2-r1");
    EXPECT_EQ(swap->from, moduled::State::enabled);
    EXPECT_EQ(swap->to, moduled::State::boot);
    ASSERT_EQ(log2.end() - swap, 4) << "after the swap: discovered, configured, enabled";
    EXPECT_EQ(swap[1].to, moduled::State::discovered);
    EXPECT_EQ(swap[3].to, moduled::State::enabled);
    ASSERT_FALSE(log1.empty());
    EXPECT_EQ(log1.back().to, moduled::State::enabled);
    EXPECT_TRUE(std::none_of(log1.begin(), log1.end(),
                             [](const auto& x) { return x.kind == moduled::RecordKind::replaced; }));

    t.join();
    const auto& hc = t.host->counters();
    EXPECT_EQ(hc.replaced_nodes, 1u);
    EXPECT_EQ(hc.closed_nodes, 0u);
    EXPECT_EQ(hc.rt_allocations, 0u);  // the whole loop, the swap included
    EXPECT_EQ(t.host->collect_replaced(), 1u);  // the old node 2, deleted here
    EXPECT_EQ(t.host->collect_replaced(), 0u);
    const auto& n1 = t.host->node(0).node->counters();
    EXPECT_EQ(t.host->node(0).node->state(), moduled::State::enabled);
    EXPECT_EQ(n1.watchdog_trips, 0u);
    EXPECT_GE(n1.a_requests, 160u);  // every cycle of the test, before and after the swap
    const auto& n2 = t.host->node(1).node->counters();
    EXPECT_EQ(t.host->node(1).node->state(), moduled::State::enabled);
    EXPECT_LT(n2.a_requests, n1.a_requests);  // counted from the swap on
    EXPECT_GE(n2.a_requests, 48u);
    EXPECT_EQ(n2.watchdog_trips, 0u);
}

// A node closed earlier (a module that died) comes back when a spare is put in; the frames
// sent to the empty slot are dropped, not handed to the spare; a second spare gets -r2.
TEST(ModuleHostVeth, ReplaceAClosedNodeOpensItAgainTwice) {
    ASSERT_EQ(::geteuid(), 0u) << "needs root (network namespaces, veth, bridge, AF_PACKET)";
    vdc::test::remove_stale_namespaces();
    TwoNodes t;
    t.bring_up();
    if (::testing::Test::HasFatalFailure()) return;
    for (int k = 0; k < 20; ++k) t.cycle(2);
    t.host->request_close(1);
    for (int k = 0; k < 100 && t.host->is_open(1); ++k) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    ASSERT_FALSE(t.host->is_open(1));
    std::this_thread::sleep_for(std::chrono::milliseconds(5));  // the frames still in flight to node 2
    // Ten cycles to the empty slot: 20 frames queue on its socket.
    for (int k = 0; k < 10; ++k) {
        const auto from = t.cycle(2);
        EXPECT_EQ(std::count(from.begin(), from.end(), t.macs[1]), 0);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
    EXPECT_EQ(t.host->request_replace(1, t.robot.modules[1]), "m2-r1");
    for (int k = 0; k < 500 && t.host->replacements(1) < 1; ++k)
        std::this_thread::sleep_for(std::chrono::milliseconds(1));
    ASSERT_EQ(t.host->replacements(1), 1u);
    EXPECT_TRUE(t.host->is_open(1));
    auto disc = t.discover(2);
    const auto* d2 = t.reply_from(disc, 1);
    ASSERT_NE(d2, nullptr) << "the reopened node does not answer DISCOVERY";
    EXPECT_EQ(text_of(d2->body.serial), "m2-r1");
    EXPECT_EQ(d2->body.state, p::ModuleState::unconfigured);
    EXPECT_EQ(d2->body.descriptor_hash, moduled::descriptor_hash(moduled::descriptor_text(t.robot.modules[1])));
    ASSERT_NE(t.reply_from(disc, 0), nullptr);
    EXPECT_EQ(t.reply_from(disc, 0)->body.state, p::ModuleState::enabled);

    // The second spare: the first one's node must be collected first (request_replace does).
    EXPECT_EQ(t.host->request_replace(1, t.robot.modules[1]), "m2-r2");
    for (int k = 0; k < 500 && t.host->replacements(1) < 2; ++k)
        std::this_thread::sleep_for(std::chrono::milliseconds(1));
    ASSERT_EQ(t.host->replacements(1), 2u);
    disc = t.discover(2);
    d2 = t.reply_from(disc, 1);
    ASSERT_NE(d2, nullptr);
    EXPECT_EQ(text_of(d2->body.serial), "m2-r2");
    EXPECT_EQ(d2->body.state, p::ModuleState::unconfigured);
    for (int k = 0; k < 5; ++k) t.cycle(2);

    t.join();
    const auto& hc = t.host->counters();
    EXPECT_EQ(hc.closed_nodes, 1u);
    EXPECT_EQ(hc.replaced_nodes, 2u);
    EXPECT_GE(hc.swap_discarded, 20u);  // the ten cycles sent to the empty slot, at least
    EXPECT_EQ(hc.rt_allocations, 0u);
    EXPECT_EQ(t.host->collect_replaced(), 1u);  // the first spare; the second request collected the closed node
    // The second spare saw only what was sent after it came in: one DISCOVERY and five cycles
    // of A and D (ignored before CONFIGURE).
    const auto& n2 = t.host->node(1).node->counters();
    EXPECT_EQ(n2.frames, 11u);
    EXPECT_EQ(n2.ignored_in_state, 10u);
    EXPECT_EQ(t.host->node(1).node->state(), moduled::State::discovered);
    EXPECT_EQ(t.host->node(0).node->state(), moduled::State::enabled);
}

namespace {

// A joint with a descriptor of its own (as a CAN drive's socket), an eventfd the test makes
// readable, which it offers in wait_fd() only while `watched` (a Cia402Joint stops offering
// its socket once it knows the cycle's period).
class EventJoint final : public drv::JointHardware {
public:
    EventJoint() : fd_(::eventfd(0, EFD_NONBLOCK)) {}
    ~EventJoint() override { ::close(fd_); }
    void signal() const {
        const std::uint64_t one = 1;
        ASSERT_EQ(::write(fd_, &one, sizeof one), static_cast<ssize_t>(sizeof one));
    }
    std::atomic<bool> watched{true};
    std::atomic<int> readable_polls{0};

    bool read(drv::JointReading& out) noexcept override {
        out = {0.1, 0.0, true, 1};
        return true;
    }
    bool command_torque(double) noexcept override { return false; }
    bool enable() noexcept override { return false; }
    void disable() noexcept override {}
    void set_brake(bool) noexcept override {}
    drv::FaultBits faults() const noexcept override { return 0; }
    void clear_faults() noexcept override {}
    int wait_fd() const noexcept override { return watched.load() ? fd_ : -1; }
    void poll(bool readable) noexcept override {
        if (!readable) return;
        std::uint64_t v;
        (void)::read(fd_, &v, sizeof v);  // taken: readable again only when signalled again
        readable_polls.fetch_add(1);
    }

private:
    int fd_;
};

}  // namespace

// The host wakes for a joint's descriptor while the joint offers one, and stops when it is
// withdrawn (and takes it back when it is offered again): no wake-up per frame for a driver
// that drains its bus on its own schedule.
TEST(ModuleHostVeth, AJointsDescriptorIsWatchedWhileItIsOffered) {
    ASSERT_EQ(::geteuid(), 0u) << "needs root (network namespaces, veth, bridge, AF_PACKET)";
    vdc::test::remove_stale_namespaces();
    Bus bus(1);
    const RobotDescription robot = load_robot_file(std::string(VDCBUS_SOURCE_DIR) + "/robots/demo6.yaml");
    auto joint = std::make_unique<EventJoint>();
    EventJoint& j = *joint;
    moduled::HostedNode h;
    h.name = "m1";
    h.module = 1;
    h.joint = std::move(joint);
    drv::EthConfig ec;
    ec.interface = "vdcbus0";
    ec.group = robot.protocol.group_mac;
    ec.read_first = false;
    {
        const drv::NetnsScope in(bus.module_ns[0]->name());
        h.transport = std::make_unique<drv::EthTransport>(ec);
    }
    h.recipe.gains = robot.control;
    h.recipe.serial = "m1";
    h.transitions = std::make_unique<rt::SpscRing<moduled::TransitionRecord>>(64);
    moduled::NodeParts parts = moduled::build_node(robot.modules[0], h.recipe, h.recipe.serial, *h.joint, h.transitions.get());
    h.descriptor_text = std::move(parts.descriptor_text);
    h.node = std::move(parts.node);
    h.master = drv::Address{robot.protocol.group_mac, 0};
    std::vector<moduled::HostedNode> nodes;
    nodes.push_back(std::move(h));
    moduled::HostOptions hopt;
    hopt.max_wait_ns = 20'000'000;  // the default: an unwatched descriptor waits at least this long
    moduled::ModuleHost host(std::move(nodes), hopt);
    std::atomic<bool> stop{false};
    std::thread rt([&] { host.run(stop); });
    const auto wait_for_polls = [&](int n, int ms) {
        for (int k = 0; k < ms && j.readable_polls.load() < n; ++k) std::this_thread::sleep_for(std::chrono::milliseconds(1));
        return j.readable_polls.load();
    };

    j.signal();
    EXPECT_EQ(wait_for_polls(1, 1000), 1);  // watched: poll(true) for it
    j.watched.store(false);
    // The host notices at its next wake-up (within max_wait_ns); from then on a readable
    // descriptor wakes nobody, and poll(true) is not called for it.
    std::this_thread::sleep_for(std::chrono::milliseconds(60));
    j.signal();
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    EXPECT_EQ(j.readable_polls.load(), 1);
    j.watched.store(true);  // offered again, still readable from the signal above
    EXPECT_EQ(wait_for_polls(2, 1000), 2);

    stop.store(true);
    rt.join();
    EXPECT_EQ(host.counters().joint_wait_changes, 2u);
    EXPECT_EQ(host.counters().joint_wakeups, 2u);
    EXPECT_EQ(host.counters().rt_allocations, 0u);
}
