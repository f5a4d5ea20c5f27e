// vdc-moduled as a process on a veth pair (label veth, needs root): a master built from
// EthTransport and the protocol library's master encoders talks to it; the joint is a
// SimulatedJoint on a segment this test owns, so the torque the daemon commands and the
// watchdog's torque-off are read straight from shared memory.
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <array>
#include <chrono>
#include <cstdlib>
#include <string>
#include <thread>
#include <vector>

#include "sim_heartbeat.hpp"
#include "vdcbus/drivers/eth_transport.hpp"
#include "vdcbus/drivers/shared_segment.hpp"
#include "vdcbus/protocol/cyclic.hpp"
#include "vdcbus/protocol/ethernet.hpp"
#include "vdcbus/protocol/management.hpp"

extern char** environ;
using namespace vdc;
namespace p = vdc::proto;

namespace {

struct VethPair {
    std::string a, b;
    VethPair() {
        const std::string id = std::to_string(::getpid() % 100000);
        a = "vdcmd" + id + "a";
        b = "vdcmd" + id + "b";
        std::system(("ip link del " + a + " 2>/dev/null").c_str());  // debris of an earlier run
        ok = std::system(("ip link add " + a + " type veth peer name " + b + " && ip link set " + a +
                          " up && ip link set " + b + " up").c_str()) == 0;
    }
    ~VethPair() { std::system(("ip link del " + a + " 2>/dev/null").c_str()); }
    bool ok = false;
};

struct Daemon {
    pid_t pid = -1;
    explicit Daemon(const std::vector<std::string>& args) {
        std::vector<char*> argv;
        for (const auto& s : args) argv.push_back(const_cast<char*>(s.c_str()));
        argv.push_back(nullptr);
        if (posix_spawn(&pid, argv[0], nullptr, nullptr, argv.data(), environ) != 0) pid = -1;
    }
    int stop() {
        if (pid <= 0) return -1;
        ::kill(pid, SIGTERM);
        int st = 0;
        ::waitpid(pid, &st, 0);
        pid = -1;
        return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
    }
    ~Daemon() {
        if (pid > 0) {
            ::kill(pid, SIGKILL);
            ::waitpid(pid, nullptr, 0);
        }
    }
};

struct Bus {
    drv::EthTransport eth;
    p::ProtocolConfig cfg;
    std::array<std::uint8_t, 1600> tx{}, rx{};
    explicit Bus(const drv::EthConfig& c) : eth(c) { cfg.profile = p::Profile::full32; }
    void send(const drv::MacAddress& dst, const p::Encoded& e) {
        ASSERT_TRUE(e.ok());
        const std::size_t len = std::max(e.length, p::kEthMinPayload);
        std::fill(tx.begin() + static_cast<std::ptrdiff_t>(e.length), tx.begin() + static_cast<std::ptrdiff_t>(len), 0);
        ASSERT_EQ(eth.send({dst, 0}, {tx.data(), len}), drv::Status::ok);
    }
    // Next message of `type` within `ms`; its source in `from`.
    std::span<const std::uint8_t> wait_for(p::MsgType type, int ms, drv::Address* from = nullptr) {
        const drv::MonoNs deadline = vdc::rt::now_ns() + ms * 1'000'000LL;
        drv::Received r;
        while (eth.receive(rx, deadline, r) == drv::Status::ok) {
            const auto m = p::decode_message({rx.data(), r.length});
            if (m.ok() && m.value.header.type == type) {
                if (from) *from = r.source;
                return {rx.data(), r.length};
            }
        }
        return {};
    }
};

}  // namespace

TEST(ModuleDaemonVeth, DiscoverConfigureDriveWatchdogShutdown) {
    if (::geteuid() != 0) GTEST_SKIP() << "needs root (veth pair, AF_PACKET)";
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
