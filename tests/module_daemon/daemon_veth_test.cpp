// vdc-moduled as a process on a veth pair (label veth, needs root): a master built from
// EthTransport and the protocol library's master encoders talks to it; the joint is a
// SimulatedJoint on a segment this test owns, so the torque the daemon commands and the
// watchdog's torque-off are read straight from shared memory.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <linux/if_packet.h>
#include <net/if.h>
#include <sys/socket.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <array>
#include <chrono>
#include <cstdlib>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <tuple>
#include <vector>

#include "sim_heartbeat.hpp"
#include "cycle_driver.hpp"
#include "daemon_process.hpp"
#include "session_tagger.hpp"
#include "vdcbus/drivers/eth_transport.hpp"
#include "vdcbus/drivers/shared_segment.hpp"
#include "vdcbus/protocol/crc32c.hpp"
#include "vdcbus/protocol/cyclic.hpp"
#include "vdcbus/protocol/ethernet.hpp"
#include "vdcbus/protocol/management.hpp"
#include "vdcbus/protocol/auth.hpp"
#include "vdcbus/robot/key_file.hpp"
#include "vdcbus/robot/robot_file.hpp"

using namespace vdc;
namespace p = vdc::proto;

namespace {

using test::Bus;
using test::Daemon;

// Veth pairs named vdcmd<pid><tag>a/b.
struct VethPair : test::VethPair {
    explicit VethPair(const std::string& tag = "") : test::VethPair("vdcmd", tag) {}
};

}  // namespace

TEST(ModuleDaemonVeth, DiscoverConfigureDriveWatchdogShutdown) {
    if (::geteuid() != 0) GTEST_FAIL() << "needs root (veth pair, AF_PACKET)";
    VethPair veth;
    ASSERT_TRUE(veth.ok) << "cannot create veth pair " << veth.a << "/" << veth.b;
    const std::string shm = "vdcmdtest" + std::to_string(::getpid());
    auto seg = drv::sim::SharedSegment::create(shm, 6, 1e-3, drv::sim::ClockMode::realtime);
    seg.segment().header.running.store(1);
    auto& slot = seg.segment().slots[0];
    const vdc::test::SimHeartbeat heartbeat(seg);

    Daemon d({VDC_MODULED_BIN, "--interface", veth.a, "--robot", std::string(VDCBUS_SOURCE_DIR) + "/robots/demo6.yaml",
              "--module", "1", "--joint", "sim:" + shm, "--controller", "torque", "--priority", "0"});
    ASSERT_GT(d.pid, 0);
    drv::EthConfig ec;
    ec.interface = veth.b;
    ec.group = p::ProtocolConfig{}.group_mac;
    Bus bus(ec);
    const drv::MacAddress group = *ec.group;

    // Discovery (retried while the daemon starts up).
    drv::Address module{};
    std::span<const std::uint8_t> reply;
    for (int i = 0; i < 50 && reply.empty(); ++i) {
        bus.send(group, p::encode_discovery_request(bus.tx, {0, 0, 1, {}}, p::Profile::full32));
        reply = bus.wait_for(p::MsgType::discovery_reply, 100, &module);
    }
    ASSERT_FALSE(reply.empty()) << "no DISCOVERY_REPLY from vdc-moduled";
    const auto disc = p::decode_discovery_reply(reply);
    ASSERT_TRUE(disc.ok());
    EXPECT_EQ(std::string(disc.value.body.name.data(), p::fixed_text_length(disc.value.body.name)), "m1");

    const std::uint16_t session = 0x2222;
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
    EXPECT_EQ(p::decode_status_report(reply).value.body.state, p::ModuleState::enabled);
    EXPECT_EQ(slot.enabled.load(), 1u);

    // Cycles in torque mode: A, then D = 1.5 N·m. The watchdog is 3 ms: keep each period short.
    for (std::uint32_t k = 1; k <= 20; ++k) {
        bus.send(group, p::encode_a_request(bus.tx, bus.cfg, {k, session, 2, {}}, 1, 1));
        ASSERT_FALSE(bus.wait_for(p::MsgType::a_reply, 100).empty()) << "no A_REPLY in cycle " << k;
        const CommD dv{1.5};
        bus.send(group, p::encode_d(bus.tx, bus.cfg, {k, session, 2, {}}, 1, std::span<const CommD>(&dv, 1)));
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
    // The daemon may already have faulted if this machine stalled us > 3 ms; either way the
    // torque it commanded last was D's value (enabled) or it has switched the drive off.
    EXPECT_TRUE(slot.torque.load() == 1.5 || slot.enabled.load() == 0u);
    EXPECT_GE(slot.command_count.load(), 1u);

    // Master silent: the watchdog switches the drive off and reports the fault.
    reply = bus.wait_for(p::MsgType::status_report, 500);
    ASSERT_FALSE(reply.empty()) << "no fault report after the master went silent";
    const auto rep = p::decode_status_report(reply).value.body;
    EXPECT_EQ(rep.reason, p::ReportReason::fault_raised);
    EXPECT_NE(rep.fault_bits & p::fault::cycle_watchdog, 0u);
    EXPECT_EQ(slot.enabled.load(), 0u);
    EXPECT_EQ(slot.brake.load(), 1u);

    EXPECT_EQ(d.stop(), 0);
    EXPECT_EQ(slot.client_pid.load(), 0u);  // detached
}

namespace {

std::string read_text(const std::string& path) {
    std::ifstream f(path);
    std::stringstream s;
    s << f.rdbuf();
    return s.str();
}

void write_text(const std::string& path, const std::string& text) { std::ofstream(path) << text; }

std::string text_of(const std::array<char, 16>& a) { return std::string(a.data(), p::fixed_text_length(a)); }

RobotDescription demo6() { return load_robot_file(std::string(VDCBUS_SOURCE_DIR) + "/robots/demo6.yaml"); }

}  // namespace

// --spare-robot is checked before anything is opened, as --robot is: exit 2, naming the file.
TEST(ModuleDaemonVeth, SpareRobotValidatedAtStartUp) {
    const std::string dir = "/tmp/vdcmdspare" + std::to_string(::getpid());
    std::system(("mkdir -p " + dir).c_str());
    RobotDescription one = demo6();
    one.modules.resize(1);
    write_text(dir + "/one.yaml", robot_to_yaml(one));
    std::string bad = read_text(std::string(VDCBUS_SOURCE_DIR) + "/robots/demo6.yaml");
    const std::size_t at = bad.find("torque: 11.0");
    ASSERT_NE(at, std::string::npos);
    bad.replace(at, 12, "torque: -1.0");
    write_text(dir + "/bad.yaml", bad);
    const auto run = [&](const std::string& spare) {
        Daemon d({VDC_MODULED_BIN, "--interface", "lo", "--robot",
                  std::string(VDCBUS_SOURCE_DIR) + "/robots/demo6.yaml", "--module", "1-2", "--joint", "sim:none", "--spare-robot", spare},
                 dir + "/stderr.txt");
        const int rc = d.wait_exit(5000);
        return std::pair{rc, read_text(dir + "/stderr.txt")};
    };
    auto [rc, err] = run(dir + "/one.yaml");
    EXPECT_EQ(rc, 2);
    EXPECT_NE(err.find("--spare-robot " + dir + "/one.yaml: has 1 modules, but module 2 is hosted"), std::string::npos)
        << err;
    std::tie(rc, err) = run(dir + "/bad.yaml");
    EXPECT_EQ(rc, 2);
    EXPECT_NE(err.find(dir + "/bad.yaml:35: modules[0].limits.torque"), std::string::npos) << err;
    std::tie(rc, err) = run(dir + "/missing.yaml");
    EXPECT_EQ(rc, 2);
    EXPECT_NE(err.find("--spare-robot"), std::string::npos) << err;
    std::system(("rm -rf " + dir).c_str());
}

// The real signal: SIGRTMIN with value 2 (sigqueue) puts the spare of --spare-robot in for
// module 2 of a running two-module vdc-moduled, while module 1 runs on.
TEST(ModuleDaemonVeth, SigrtminReplacesModuleTwoWithTheSpare) {
    if (::geteuid() != 0) GTEST_FAIL() << "needs root (veth pairs, AF_PACKET)";
    VethPair v1("x"), v2("y");
    ASSERT_TRUE(v1.ok && v2.ok) << "cannot create veth pairs";
    const std::string dir = "/tmp/vdcmdswap" + std::to_string(::getpid());
    std::system(("rm -rf " + dir + " && mkdir -p " + dir).c_str());
    RobotDescription spare = demo6();
    spare.modules[1].tip_frame.p.z() += 0.05;  // a longer distal link: an incompatible spare
    write_text(dir + "/spare.yaml", robot_to_yaml(spare));
    const std::string spare_text = module_to_yaml(spare.modules[1]);
    ASSERT_NE(spare_text, module_to_yaml(demo6().modules[1]));

    const std::string shm = "vdcmdswap" + std::to_string(::getpid());
    auto seg = drv::sim::SharedSegment::create(shm, 6, 1e-3, drv::sim::ClockMode::realtime);
    seg.segment().header.running.store(1);
    auto& slots = seg.segment().slots;
    const vdc::test::SimHeartbeat heartbeat(seg);
    // The shipped watchdog (50 periods) and real-time priority: module 1 is cycled at its
    // configured 1 kHz by a CycleDriver while the test manages module 2 (polls of tens of ms,
    // descriptor reads) and the daemon's main thread builds the spare. Run at SCHED_OTHER
    // (--priority 0) the host missed module 1's A in 1-5 of ~20 cycles in 2 of ~30 runs (one in
    // CI); at its default priority its thread is not delayed by the main thread's work.
    Daemon d({VDC_MODULED_BIN, "--module", "1-2", "--interface", v1.a, "--interface", v2.a, "--robot",
              std::string(VDCBUS_SOURCE_DIR) + "/robots/demo6.yaml", "--spare-robot", dir + "/spare.yaml", "--joint",
              "sim:" + shm, "--controller", "torque", "--log", dir + "/log.txt", "--json", dir + "/m{K}.json"});
    ASSERT_GT(d.pid, 0);
    std::array<std::unique_ptr<Bus>, 2> bus;
    for (int k = 0; k < 2; ++k) {
        drv::EthConfig ec;
        ec.interface = k == 0 ? v1.b : v2.b;
        ec.group = p::ProtocolConfig{}.group_mac;
        bus[static_cast<std::size_t>(k)] = std::make_unique<Bus>(ec);
    }
    const drv::MacAddress group = p::ProtocolConfig{}.group_mac;
    const auto discover = [&](Bus& b, int ms, drv::Address* from) {
        b.send(group, p::encode_discovery_request(b.tx, {0, 0, 1, {}}, p::Profile::full32));
        const auto r = b.wait_for(p::MsgType::discovery_reply, ms, from);
        return r.empty() ? std::optional<p::Management<p::DiscoveryReply>>{} : p::decode_discovery_reply(r).value;
    };

    // Both modules up: discovered, configured (addresses 1, 2), enabled, driven.
    const std::uint16_t session = 0x2323;
    std::array<drv::Address, 2> mac{};
    for (std::size_t k = 0; k < 2; ++k) {
        std::optional<p::Management<p::DiscoveryReply>> r;
        for (int i = 0; i < 50 && !r; ++i) r = discover(*bus[k], 100, &mac[k]);
        ASSERT_TRUE(r) << "no DISCOVERY_REPLY from module " << k + 1;
        EXPECT_EQ(text_of(r->body.serial), k == 0 ? "m1" : "m2");
        p::Configure c;
        c.address = static_cast<std::uint8_t>(k + 1);
        c.profile = p::Profile::full32;
        c.session = session;
        c.cycle_rate_hz = 1000;
        bus[k]->send(mac[k].mac, p::encode_configure(bus[k]->tx, {0, 0, 1, {}}, p::Profile::full32, 0, c));
        auto st = bus[k]->wait_for(p::MsgType::status_report, 1000);
        ASSERT_FALSE(st.empty());
        EXPECT_EQ(p::decode_status_report(st).value.body.state, p::ModuleState::configured);
        bus[k]->send(group, p::encode_state_command(bus[k]->tx, {0, session, 1, {}}, p::Profile::full32,
                                                    c.address, p::StateCommandCode::enable));
        st = bus[k]->wait_for(p::MsgType::status_report, 1000);
        ASSERT_FALSE(st.empty());
        EXPECT_EQ(p::decode_status_report(st).value.body.state, p::ModuleState::enabled);
    }
    std::uint32_t cyc = 1;
    const std::array<CommD, 2> dv{CommD{1.25}, CommD{2.25}};
    const auto cycle = [&](std::size_t k) {  // one torque-mode cycle on module k+1's bus; true if A was answered
        Bus& b = *bus[k];
        b.send(group, p::encode_a_request(b.tx, b.cfg, {cyc, session, 2, {}}, 1, 2));
        const bool answered = !b.wait_for(p::MsgType::a_reply, 20).empty();
        b.send(group, p::encode_d(b.tx, b.cfg, {cyc, session, 2, {}}, 1, dv));
        return answered;
    };
    for (int i = 0; i < 20; ++i, ++cyc) {
        EXPECT_TRUE(cycle(0));
        EXPECT_TRUE(cycle(1));
    }
    drv::EthConfig ec1;
    ec1.interface = v1.b;
    ec1.group = p::ProtocolConfig{}.group_mac;
    auto master1 = std::make_unique<vdc::test::CycleDriver>(ec1, session, 1, std::vector<CommD>{dv[0]}, cyc);
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
    EXPECT_EQ(slots[1].torque.load(), 2.25);
    EXPECT_EQ(slots[1].enabled.load(), 1u);

    // A value that names no hosted module changes nothing; 2 swaps module 2.
    ASSERT_EQ(::sigqueue(d.pid, SIGRTMIN, sigval{.sival_int = 7}), 0);
    ASSERT_EQ(::sigqueue(d.pid, SIGRTMIN, sigval{.sival_int = 2}), 0);
    std::optional<p::Management<p::DiscoveryReply>> r2;
    for (int i = 0; i < 100; ++i) {  // module 1 is driven all along (master1)
        r2 = discover(*bus[1], 20, nullptr);
        if (r2 && text_of(r2->body.serial) == "m2-r1") break;
    }
    ASSERT_TRUE(r2) << "module 2 answers no DISCOVERY after SIGRTMIN";
    EXPECT_EQ(text_of(r2->body.serial), "m2-r1");
    EXPECT_EQ(r2->body.state, p::ModuleState::unconfigured);
    EXPECT_EQ(r2->header.address, p::kUnconfigured);
    EXPECT_EQ(r2->body.descriptor_length, spare_text.size());
    EXPECT_EQ(slots[1].enabled.load(), 0u);  // the module taken out: off and braked
    EXPECT_EQ(slots[1].brake.load(), 1u);
    EXPECT_FALSE(cycle(1));  // the spare is not configured: A unanswered
    // Its descriptor read returns the spare's text.
    std::string got;
    for (std::uint32_t total = 1; got.size() < total;) {
        bus[1]->send(mac[1].mac, p::encode_descriptor_read_request(bus[1]->tx, {0, 0, 1, {}}, p::Profile::full32, 0,
                                                                   {static_cast<std::uint32_t>(got.size()), 200}));
        const auto rr = bus[1]->wait_for(p::MsgType::descriptor_read_reply, 500);
        ASSERT_FALSE(rr.empty()) << "no descriptor read reply at offset " << got.size();
        const auto dd = p::decode_descriptor_read_reply(rr);
        ASSERT_TRUE(dd.ok());
        ASSERT_FALSE(dd.value.body.chunk.empty());
        total = dd.value.body.total_length;
        got.append(reinterpret_cast<const char*>(dd.value.body.chunk.data()), dd.value.body.chunk.size());
    }
    EXPECT_EQ(got, spare_text);
    // Module 1 is what it was.
    const auto r1 = discover(*bus[0], 500, nullptr);
    ASSERT_TRUE(r1);
    EXPECT_EQ(text_of(r1->body.serial), "m1");
    EXPECT_EQ(r1->body.state, p::ModuleState::enabled);
    EXPECT_EQ(slots[0].torque.load(), 1.25);
    EXPECT_EQ(slots[0].enabled.load(), 1u);
    const std::uint64_t driven = master1->cycles(), answered = master1->answered();
    EXPECT_TRUE(master1->realtime()) << "the cycle driver did not get SCHED_FIFO";
    EXPECT_GE(answered, driven * 9 / 10) << "module 1's A answered in " << answered << " of " << driven << " cycles";

    EXPECT_EQ(d.stop(), 0);
    master1.reset();
    const std::string log = read_text(dir + "/log.txt");
    EXPECT_NE(log.find("m2: replaced by a spare (serial 'm2-r1')"), std::string::npos) << log;
    EXPECT_NE(log.find("SIGRTMIN with value 7: not a hosted module"), std::string::npos) << log;
    const auto j1 = nlohmann::json::parse(read_text(dir + "/m1.json"));
    const auto j2 = nlohmann::json::parse(read_text(dir + "/m2.json"));
    EXPECT_EQ(j1["replacements"], 0);
    EXPECT_EQ(j1["serial"], "m1");
    EXPECT_EQ(j1["state"], "enabled");
    EXPECT_EQ(j1["counters"]["watchdog_trips"], 0);
    EXPECT_EQ(j2["replacements"], 1);
    EXPECT_EQ(j2["serial"], "m2-r1");
    EXPECT_EQ(j2["state"], "discovered");
    EXPECT_EQ(j2["closed_in_host"], false);
    EXPECT_EQ(j2["host"]["replaced_nodes"], 1);
    EXPECT_EQ(j2["counters"]["torque_commands"], 0);  // the spare's counters start at zero
    std::system(("rm -rf " + dir).c_str());
}

namespace {

// Another station on the bus: whole Ethernet frames with a source MAC of its own, sent from an
// AF_PACKET socket on the test's end of the veth (what a laptop on the switch can do).
struct Rogue {
    int fd = -1;
    int ifindex = 0;
    drv::MacAddress mac{0x02, 0x00, 0x00, 0x00, 0x0e, 0x0e};
    explicit Rogue(const std::string& iface) {
        fd = ::socket(AF_PACKET, SOCK_RAW, 0);
        ifindex = static_cast<int>(if_nametoindex(iface.c_str()));
    }
    ~Rogue() {
        if (fd >= 0) ::close(fd);
    }
    void send(const drv::MacAddress& dst, std::span<const std::uint8_t> message) {
        std::array<std::uint8_t, p::kEthMaxFrame> frame{};
        std::copy(message.begin(), message.end(), frame.begin() + p::kEthHeaderBytes);
        const p::Encoded n = p::finish_eth_frame(frame, {dst, mac, p::ProtocolConfig{}.ethertype}, message.size());
        ASSERT_TRUE(n.ok());
        sockaddr_ll to{};
        to.sll_family = AF_PACKET;
        to.sll_ifindex = ifindex;
        to.sll_halen = 6;
        std::copy(dst.begin(), dst.end(), to.sll_addr);
        ASSERT_EQ(::sendto(fd, frame.data(), n.length, 0, reinterpret_cast<const sockaddr*>(&to), sizeof to),
                  static_cast<ssize_t>(n.length));
    }
};

// One module (torque mode, --json) on a veth pair for the attack tests, with the test's master
// on the other end and an AF_PACKET station beside it. `key`: the daemon gets the bus key and
// the test's master tags what it sends (send()).
struct AttackRig {
    VethPair veth;
    std::string shm, json_path;
    std::optional<drv::sim::SharedSegment> seg;
    std::unique_ptr<vdc::test::SimHeartbeat> heartbeat;
    std::unique_ptr<Daemon> daemon;
    std::unique_ptr<Bus> bus;
    std::unique_ptr<Rogue> rogue;
    std::optional<p::AuthKey> key;
    std::optional<vdc::test::SessionTagger> tagger;  // with a key: tags as vdc-master does
    drv::MacAddress group{}, master_mac{};
    drv::Address module{};
    const std::uint16_t session;

    AttackRig(const std::string& tag, std::uint16_t session_id, const std::string& key_path = "")
        : veth(tag), session(session_id) {
        const std::string base = "/tmp/vdcmd" + tag + std::to_string(::getpid());
        shm = "vdcmd" + tag + std::to_string(::getpid());
        json_path = base + ".json";
        seg.emplace(drv::sim::SharedSegment::create(shm, 6, 1e-2, drv::sim::ClockMode::realtime));
        seg->segment().header.running.store(1);
        heartbeat = std::make_unique<vdc::test::SimHeartbeat>(*seg);
        std::vector<std::string> args{VDC_MODULED_BIN, "--interface", veth.a, "--robot",
                                      std::string(VDCBUS_SOURCE_DIR) + "/robots/demo6.yaml", "--module", "1",
                                      "--joint", "sim:" + shm, "--controller", "torque", "--priority", "0", "--json",
                                      json_path};
        if (!key_path.empty()) {
            key = load_bus_key(key_path);
            args.insert(args.end(), {"--auth-key", key_path});
        }
        daemon = std::make_unique<Daemon>(args);
        drv::EthConfig ec;
        ec.interface = veth.b;
        ec.group = p::ProtocolConfig{}.group_mac;
        group = *ec.group;
        bus = std::make_unique<Bus>(ec);
        master_mac = bus->eth.local_address().mac;
        if (key) {
            tagger.emplace();
            tagger->bus = *key;
            tagger->master_nonce = random_nonce();
            tagger->master_id = master_mac;
            tagger->session = session;
        }
        rogue = std::make_unique<Rogue>(veth.b);
    }
    ~AttackRig() { std::remove(json_path.c_str()); }
    drv::sim::ModuleSlot& slot() { return seg->segment().slots[0]; }
    // The test's master sends what an encoder wrote into bus->tx (tagged when there is a key).
    void send(const drv::MacAddress& to, const p::Encoded& e) {
        ASSERT_TRUE(e.ok());
        bus->send(to, tagger ? tagger->tag(bus->tx, e.length) : e);
    }
    // Discovery, CONFIGURE at 100 Hz (the 50-period watchdog is 0.5 s, far beyond this
    // machine's stalls) and ENABLE; true once the module is enabled.
    bool bring_up() {
        std::span<const std::uint8_t> reply;
        for (int i = 0; i < 50 && reply.empty(); ++i) {
            send(group, p::encode_discovery_request(bus->tx, {0, 0, 1, {}}, p::Profile::full32));
            reply = bus->wait_for(p::MsgType::discovery_reply, 100, &module);
        }
        if (reply.empty()) return false;
        if (key) {  // the module's answer carries its own tag
            const auto v = p::decode_message(reply);
            EXPECT_TRUE(v.ok() && p::check_auth_tag(v.value, reply, *key, module.mac) == p::AuthCheck::ok);
        }
        p::Configure c;
        c.address = 1;
        c.profile = p::Profile::full32;
        c.session = session;
        c.cycle_rate_hz = 100;
        send(module.mac, p::encode_configure(bus->tx, {0, 0, 1, {}}, p::Profile::full32, 0, c));
        reply = bus->wait_for(p::MsgType::status_report, 1000);
        if (reply.empty()) return false;
        if (tagger) {
            // Its acceptance carries its nonce: the session's keys follow, and ENABLE goes to
            // it alone under its own key, with the next management sequence (docs/protocol.md §3.7).
            EXPECT_TRUE(tagger->learn(reply, module.mac)) << "no module nonce in the reply to CONFIGURE";
            send(module.mac, p::encode_state_command(bus->tx, {1, session, 1, {}}, p::Profile::full32, 1,
                                                     p::StateCommandCode::enable));
        } else {
            send(group, p::encode_state_command(bus->tx, {0, session, 1, {}}, p::Profile::full32, 1,
                                                p::StateCommandCode::enable));
        }
        return !bus->wait_for(p::MsgType::status_report, 1000).empty() && slot().enabled.load() == 1u;
    }
    // The daemon's --json after it stopped.
    nlohmann::json stop_and_report() {
        EXPECT_EQ(daemon->stop(), 0);
        return nlohmann::json::parse(read_text(json_path));
    }
};

}  // namespace

// The black channel's rules on the real transport, without keys: another station on the bus
// sends a D for the current cycle before the master's, a broadcast STOP, a CONFIGURE into its
// own session and a RESET with the session id it read; a replay of an old cycle's A and D
// comes even with the master's own MAC. None of it moves the joint or the state, and the
// daemon counts each by reason (--json).
TEST(ModuleDaemonVeth, AnotherStationCannotReplayStopOrTakeOverTheModule) {
    if (::geteuid() != 0) GTEST_FAIL() << "needs root (veth pair, AF_PACKET)";
    AttackRig t("r", 0x2323);
    ASSERT_TRUE(t.veth.ok) << "cannot create veth pair " << t.veth.a << "/" << t.veth.b;
    ASSERT_GE(t.rogue->fd, 0);
    ASSERT_TRUE(t.bring_up()) << "vdc-moduled did not come up";
    Bus& bus = *t.bus;
    Rogue& rogue = *t.rogue;
    auto& slot = t.slot();
    const drv::MacAddress group = t.group;
    const drv::Address module = t.module;
    const std::uint16_t session = t.session;
    p::Configure c;
    c.address = 1;
    c.profile = p::Profile::full32;
    c.session = session;
    c.cycle_rate_hz = 100;
    std::array<std::uint8_t, 256> buf{};
    const auto encoded = [&](const p::Encoded& e) { return std::vector<std::uint8_t>(buf.begin(), buf.begin() + e.length); };
    const CommD master_d{1.5}, forged_d{9.0};
    std::vector<std::uint8_t> old_a, old_d;
    for (std::uint32_t k = 1; k <= 10; ++k) {
        bus.send(group, p::encode_a_request(bus.tx, bus.cfg, {k, session, 2, {}}, 1, 1));
        ASSERT_FALSE(bus.wait_for(p::MsgType::a_reply, 500).empty()) << "no A_REPLY in cycle " << k;
        if (k == 3) {
            old_a = encoded(p::encode_a_request(buf, bus.cfg, {k, session, 2, {}}, 1, 1));
            old_d = encoded(p::encode_d(buf, bus.cfg, {k, session, 2, {}}, 1, std::span<const CommD>(&forged_d, 1)));
        }
        // The rogue's D for this cycle goes first; the master's follows.
        rogue.send(group, encoded(p::encode_d(buf, bus.cfg, {k, session, 2, {}}, 1, std::span<const CommD>(&forged_d, 1))));
        std::this_thread::sleep_for(std::chrono::milliseconds(2));
        bus.send(group, p::encode_d(bus.tx, bus.cfg, {k, session, 2, {}}, 1, std::span<const CommD>(&master_d, 1)));
        std::this_thread::sleep_for(std::chrono::milliseconds(8));
        EXPECT_EQ(slot.torque.load(), 1.5) << "cycle " << k;
    }
    // A replay of cycle 3 with the master's own MAC: not newer, refused.
    std::copy(old_a.begin(), old_a.end(), bus.tx.begin());
    bus.send(group, p::Encoded{old_a.size()});
    std::copy(old_d.begin(), old_d.end(), bus.tx.begin());
    bus.send(group, p::Encoded{old_d.size()});
    // STOP from another station, session 0; CONFIGURE into its own session; RESET with ours.
    rogue.send(group, encoded(p::encode_state_command(buf, {0, 0, 1, {}}, p::Profile::full32, p::kBroadcast,
                                                      p::StateCommandCode::stop)));
    p::Configure takeover = c;
    takeover.session = 0x0BAD;
    rogue.send(module.mac, encoded(p::encode_configure(buf, {0, 0, 1, {}}, p::Profile::full32, 1, takeover)));
    rogue.send(module.mac, encoded(p::encode_state_command(buf, {0, session, 1, {}}, p::Profile::full32, 1,
                                                           p::StateCommandCode::reset)));
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    EXPECT_EQ(slot.enabled.load(), 1u) << "another station stopped the module";
    EXPECT_EQ(slot.torque.load(), 1.5);
    // Still the master's: its next cycle runs.
    bus.send(group, p::encode_a_request(bus.tx, bus.cfg, {11, session, 2, {}}, 1, 1));
    EXPECT_FALSE(bus.wait_for(p::MsgType::a_reply, 500).empty());
    const auto j = t.stop_and_report();
    const auto& cnt = j["counters"];
    EXPECT_EQ(j["session"].get<int>(), session) << cnt.dump();
    EXPECT_EQ(cnt["foreign_source"].get<long>(), 12) << cnt.dump();  // 10 D, the STOP, the RESET
    EXPECT_EQ(cnt["configure_refused_owned"].get<long>(), 1) << cnt.dump();
    EXPECT_EQ(cnt["cycle_not_newer"].get<long>(), 1) << cnt.dump();
    EXPECT_EQ(cnt["torque_commands"].get<long>(), 10) << cnt.dump();
}

// With the bus key (--auth-key), a station that sends with the master's own MAC and session
// (what the freshness and ownership rules cannot tell apart) still commands nothing: its D
// without a tag, or tagged with a key of its own, is refused before it is decoded, and the
// master's tagged D acts every cycle; nor does its STOP, RESET, takeover, garbage tag, or a
// replay of the master's own ENABLE change the state. Each is counted by reason. The
// module's replies carry its tag.
TEST(ModuleDaemonVeth, WithTheBusKeyAForgerWithTheMastersMacCommandsNothing) {
    if (::geteuid() != 0) GTEST_FAIL() << "needs root (veth pair, AF_PACKET)";
    const std::string key_path = "/tmp/vdcmdkey" + std::to_string(::getpid()) + ".key";
    std::remove(key_path.c_str());
    write_new_bus_key(key_path, 1);
    AttackRig t("k", 0x2424, key_path);
    ASSERT_TRUE(t.veth.ok) << "cannot create veth pair " << t.veth.a << "/" << t.veth.b;
    Rogue& forger = *t.rogue;
    ASSERT_GE(forger.fd, 0);
    forger.mac = t.master_mac;  // spoofed
    const bool up = t.bring_up();
    std::remove(key_path.c_str());  // both ends have read it by now
    ASSERT_TRUE(up) << "vdc-moduled did not come up";
    p::AuthKey forger_key = *t.key;
    forger_key.bytes[7] ^= 0x5A;
    Bus& bus = *t.bus;
    auto& slot = t.slot();
    const drv::MacAddress group = t.group, master_mac = t.master_mac;
    const std::uint16_t session = t.session;
    const auto send = [&](const drv::MacAddress& to, const p::Encoded& e) { t.send(to, e); };
    std::array<std::uint8_t, 256> buf{};
    const CommD master_d{1.5}, forged_d{9.0};
    for (std::uint32_t k = 1; k <= 10; ++k) {
        send(group, p::encode_a_request(bus.tx, bus.cfg, {k, session, 2, {}}, 1, 1));
        ASSERT_FALSE(bus.wait_for(p::MsgType::a_reply, 500).empty()) << "no A_REPLY in cycle " << k;
        // The forger's D for this cycle, first without a tag, then with its own key.
        p::Encoded e = p::encode_d(buf, bus.cfg, {k, session, 2, {}}, 1, std::span<const CommD>(&forged_d, 1));
        forger.send(group, std::span(buf).first(e.length));
        e = p::add_auth_tag(buf, e.length, forger_key, master_mac);
        forger.send(group, std::span(buf).first(e.length));
        std::this_thread::sleep_for(std::chrono::milliseconds(2));
        send(group, p::encode_d(bus.tx, bus.cfg, {k, session, 2, {}}, 1, std::span<const CommD>(&master_d, 1)));
        std::this_thread::sleep_for(std::chrono::milliseconds(8));
        EXPECT_EQ(slot.torque.load(), 1.5) << "cycle " << k;
    }
    // The management attacks, all with the master's MAC and the session read off the wire: a
    // broadcast STOP and a RESET untagged; a takeover (STOP, CONFIGURE into its own session,
    // ENABLE) tagged with its own key; a D with a 255-byte garbage tag, with key id 0 and 1;
    // and the master's own ENABLE of the bring-up played again.
    const auto forge = [&](const drv::MacAddress& to, const p::Encoded& e, bool tag) {
        ASSERT_TRUE(e.ok());
        const p::Encoded out = tag ? p::add_auth_tag(buf, e.length, forger_key, master_mac) : e;
        forger.send(to, std::span(buf).first(out.length));
    };
    forge(group, p::encode_state_command(buf, {50, session, 1, {}}, p::Profile::full32, p::kBroadcast,
                                         p::StateCommandCode::stop), false);
    forge(t.module.mac, p::encode_state_command(buf, {51, session, 1, {}}, p::Profile::full32, 1,
                                                p::StateCommandCode::reset), false);
    forge(group, p::encode_state_command(buf, {52, session, 1, {}}, p::Profile::full32, p::kBroadcast,
                                         p::StateCommandCode::stop), true);
    p::Configure takeover;
    takeover.address = 1;
    takeover.profile = p::Profile::full32;
    takeover.session = 0x0BAD;
    takeover.cycle_rate_hz = 100;
    forge(t.module.mac, p::encode_configure(buf, {53, 0, 1, {}}, p::Profile::full32, 0, takeover), true);
    forge(t.module.mac, p::encode_state_command(buf, {54, 0x0BAD, 1, {}}, p::Profile::full32, 1,
                                                p::StateCommandCode::enable), true);
    std::array<std::uint8_t, 255> garbage{};
    garbage.fill(0xA7);
    std::array<std::uint8_t, 600> big{};
    for (int key_id : {0, 1}) {
        const p::Encoded e =
            p::encode_d(big, bus.cfg, {10, session, 2, garbage}, 1, std::span<const CommD>(&forged_d, 1));
        ASSERT_TRUE(e.ok());
        big[2] = static_cast<std::uint8_t>(big[2] | (key_id << p::kKeyIdShift));
        const std::uint32_t crc = p::crc32c(std::span(big).first(e.length - 4));
        for (std::size_t i = 0; i < 4; ++i) big[e.length - 4 + i] = static_cast<std::uint8_t>(crc >> (24 - 8 * i));
        forger.send(group, std::span(big).first(e.length));
    }
    t.send(t.module.mac, p::encode_state_command(bus.tx, {1, session, 1, {}}, p::Profile::full32, 1,
                                                 p::StateCommandCode::enable));  // the bring-up's ENABLE, again
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    EXPECT_EQ(slot.enabled.load(), 1u) << "a forged command stopped the module";
    EXPECT_EQ(slot.torque.load(), 1.5);
    send(group, p::encode_a_request(bus.tx, bus.cfg, {11, session, 2, {}}, 1, 1));
    EXPECT_FALSE(bus.wait_for(p::MsgType::a_reply, 500).empty()) << "the master's next cycle was not answered";
    const auto j = t.stop_and_report();
    const auto& cnt = j["counters"];
    EXPECT_EQ(j["auth"], "required");
    EXPECT_EQ(j["session"].get<int>(), session) << cnt.dump();
    EXPECT_EQ(cnt["auth_no_tag"].get<long>(), 12) << cnt.dump();    // 10 D, the STOP, the RESET
    EXPECT_EQ(cnt["auth_bad_tag"].get<long>(), 13) << cnt.dump();   // 10 D, STOP, CONFIGURE, ENABLE
    EXPECT_EQ(cnt["auth_wrong_key"].get<long>(), 2) << cnt.dump();  // the garbage tags
    EXPECT_EQ(cnt["management_not_newer"].get<long>(), 1) << cnt.dump();
    EXPECT_EQ(cnt["torque_commands"].get<long>(), 10) << cnt.dump();
}
