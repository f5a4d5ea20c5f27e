// vdc-replay --candump on CAN FD and classic CAN (label can; on vcan natively, else inside User-Mode Linux:
// tools/uml/run-can-tests.sh). The test plays the master against the real vdc-moduled (node 2,
// a plugin joint, torque mode) while `candump -L` records the bus: discovery, CONFIGURE,
// ENABLE, 30 cycles at 25 Hz of A_REQUEST and D carrying a different joint torque each,
// DISABLE. A fresh daemon then gets the log replayed with --timed: the replay sends exactly the
// frames on the master's functions (0, 2, 3, 4, 7), skips the recorded module's replies and the
// test's own marker frame, and the second daemon ends where the first did. The plugin joint advances a
// fixed dt per torque command, so its state depends only on the sequence of torques applied:
// the same position and velocity, to the last bit, mean the same torques in the same order.
#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <thread>

#include "command_output.hpp"
#include "daemon_process.hpp"
#include "vdcbus/drivers/can_message_transport.hpp"
#include "vdcbus/drivers/can_transport.hpp"
#include "vdcbus/protocol/can.hpp"
#include "vdcbus/protocol/cyclic.hpp"
#include "vdcbus/protocol/management.hpp"

namespace {

using namespace vdc;
namespace p = vdc::proto;

constexpr int kCycles = 30;
// A 40 ms period: a daemon drops a D that waited more than a period behind a stall of its own
// thread (d_too_old), and inside UML on a busy host the daemon (SCHED_OTHER) and the replay can
// stall for 10-20 ms; at the period of a real run the two daemons' counters would differ by chance.
constexpr std::uint32_t kRateHz = 25;
constexpr std::uint16_t kSession = 0x5151;
constexpr std::uint32_t kMarkerId = 0x1A5A5A5Au;  // an extended identifier: never vdcbus traffic

std::string env_or(const char* name, const char* fallback) {
    const char* v = std::getenv(name);
    return v && *v ? v : fallback;
}

std::string temp(const std::string& name) { return "/tmp/vdc-replay-can-" + std::to_string(::getpid()) + name; }

test::Daemon start_daemon(const std::string& iface, const std::string& json) {
    return test::Daemon({VDC_MODULED_BIN, "--bus", "can:" + iface, "--node-id", "2", "--robot",
                         std::string(VDCBUS_SOURCE_DIR) + "/robots/demo6.yaml", "--module", "2", "--joint",
                         "plugin:libvdc_joint_example.so:inertia=0.01,stiffness=0,damping=0,dt=0.001", "--controller",
                         "torque", "--priority", "0", "--json", json});
}

// The test's master end: the project's CanMessageTransport as the master station opens it.
struct Master {
    std::unique_ptr<drv::CanMessageTransport> bus;
    p::ProtocolConfig cfg;
    std::array<std::uint8_t, 1024> tx{}, rx{};
    explicit Master(const std::string& iface) : bus(drv::open_can_station(iface, drv::kCanMasterStation)) {
        cfg.profile = p::Profile::full32;
    }
    void send(const p::Encoded& e) {
        ASSERT_TRUE(e.ok());
        ASSERT_EQ(bus->send({}, std::span<const std::uint8_t>(tx.data(), e.length)), drv::Status::ok);
    }
    std::span<const std::uint8_t> wait_for(p::MsgType type, int ms) {
        const drv::MonoNs deadline = rt::now_ns() + ms * 1'000'000LL;
        drv::Received r;
        while (bus->receive(rx, deadline, r) == drv::Status::ok) {
            const auto m = p::decode_message({rx.data(), r.length});
            if (m.ok() && m.value.header.type == type) return {rx.data(), r.length};
        }
        return {};
    }
    // DISCOVERY until the daemon answers (it is starting up); before recording or replaying, so
    // that both daemons get the recorded session from its start.
    bool wait_ready() {
        for (int i = 0; i < 100; ++i) {
            const auto e = p::encode_discovery_request(tx, {0, 0, 1, {}}, p::Profile::full32);
            if (bus->send({}, std::span<const std::uint8_t>(tx.data(), e.length)) != drv::Status::ok) return false;
            if (!wait_for(p::MsgType::discovery_reply, 100).empty()) return true;
        }
        return false;
    }
};

// The torque of cycle k: different every cycle, so that another order or a lost D shows.
double torque_of(int k) { return 0.3 * std::sin(0.37 * k) + 0.01 * k; }

// The recorded master's session (the part of the test that candump records).
void play_master(Master& m) {
    m.send(p::encode_discovery_request(m.tx, {0, 0, 1, {}}, p::Profile::full32));
    ASSERT_FALSE(m.wait_for(p::MsgType::discovery_reply, 1000).empty());
    p::Configure c;
    c.address = 2;  // on CAN the node id
    c.profile = p::Profile::full32;
    c.session = kSession;
    c.cycle_rate_hz = kRateHz;
    m.send(p::encode_configure(m.tx, {0, 0, 1, {}}, p::Profile::full32, 2, c));
    auto reply = m.wait_for(p::MsgType::status_report, 1000);
    ASSERT_FALSE(reply.empty()) << "no STATUS_REPORT to CONFIGURE";
    ASSERT_EQ(p::decode_status_report(reply).value.body.state, p::ModuleState::configured);
    m.send(p::encode_state_command(m.tx, {0, kSession, 1, {}}, p::Profile::full32, 2, p::StateCommandCode::enable));
    reply = m.wait_for(p::MsgType::status_report, 1000);
    ASSERT_FALSE(reply.empty()) << "no STATUS_REPORT to ENABLE";
    ASSERT_EQ(p::decode_status_report(reply).value.body.state, p::ModuleState::enabled);
    const std::int64_t t0 = rt::now_ns();
    for (int k = 1; k <= kCycles; ++k) {
        const auto cycle = static_cast<std::uint32_t>(k);
        m.send(p::encode_a_request(m.tx, m.cfg, {cycle, kSession, 2, {}}, 2, 1));
        ASSERT_FALSE(m.wait_for(p::MsgType::a_reply, 1000).empty()) << "no A_REPLY in cycle " << k;
        const p::JointTorqueCommand tau{torque_of(k)};
        m.send(p::encode_d_joint_torque(m.tx, m.cfg, {cycle, kSession, 2, {}}, 2,
                                        std::span<const p::JointTorqueCommand>(&tau, 1)));
        rt::sleep_until_ns(t0 + k * (1'000'000'000LL / kRateHz));
    }
    m.send(p::encode_state_command(m.tx, {kCycles, kSession, 1, {}}, p::Profile::full32, 2,
                                   p::StateCommandCode::disable));
    reply = m.wait_for(p::MsgType::status_report, 1000);
    ASSERT_FALSE(reply.empty()) << "no STATUS_REPORT to DISABLE";
    EXPECT_EQ(p::decode_status_report(reply).value.body.state, p::ModuleState::configured);
}

nlohmann::json read_json(const std::string& path) {
    std::ifstream in(path);
    if (!in) return {};
    return nlohmann::json::parse(in, nullptr, false);
}

std::string read_text(const std::string& path) {
    std::ifstream in(path);
    std::stringstream s;
    s << in.rdbuf();
    return s.str();
}

// Frames of the log by who sends on their identifier: "master", "module", "other".
std::map<std::string, int> frames_by_sender(const std::string& log) {
    std::map<std::string, int> n;
    std::istringstream in(log);
    std::string ts, iface, frame;
    while (in >> ts >> iface >> frame) {
        const std::size_t hash = frame.find('#');
        if (hash != 3) {
            ++n["other"];
            continue;
        }
        const auto id = static_cast<std::uint32_t>(std::stoul(frame.substr(0, 3), nullptr, 16));
        ++n[p::can_id_from_master(id) ? "master" : "module"];
    }
    return n;
}

// Frames in `mode` of the recorded session's DISCOVERY_REQUEST, STATE_COMMAND, A_REQUEST and
// one-package D (their lengths do not depend on the values).
struct Segments {
    std::size_t discovery, state_command, a_request, d;
};
Segments segments_of(p::CanMode mode) {
    p::ProtocolConfig cfg;
    cfg.profile = p::Profile::full32;
    std::array<std::uint8_t, 256> b{};
    const p::JointTorqueCommand tau{0.1};
    auto n = [&](const p::Encoded& e) { return p::can_segment_count(e.length, mode); };
    return {n(p::encode_discovery_request(b, {0, 0, 1, {}}, p::Profile::full32)),
            n(p::encode_state_command(b, {0, kSession, 1, {}}, p::Profile::full32, 2, p::StateCommandCode::enable)),
            n(p::encode_a_request(b, cfg, {1, kSession, 2, {}}, 2, 1)),
            n(p::encode_d_joint_torque(b, cfg, {1, kSession, 2, {}}, 2,
                                       std::span<const p::JointTorqueCommand>(&tau, 1)))};
}

void record_and_replay(const std::string& iface, p::CanMode mode) {
    const std::string log = temp("-" + iface + ".log"), json1 = temp("-" + iface + "-1.json"),
                      json2 = temp("-" + iface + "-2.json"), rjson = temp("-" + iface + "-r.json");

    // ---- recording: the test is the master, candump -L writes the bus ----
    {
        auto d = start_daemon(iface, json1);
        ASSERT_GT(d.pid, 0);
        Master m(iface);
        ASSERT_TRUE(m.wait_ready()) << "vdc-moduled did not answer DISCOVERY on " << iface;
        // Line-buffered, so that the marker shows when candump has begun recording.
        test::Daemon dump({"/bin/sh", "-c", "exec stdbuf -oL candump -L " + iface + " > " + log});
        ASSERT_GT(dump.pid, 0);
        drv::CanConfig mc;
        mc.interface = iface;
        mc.fd = false;  // a classic frame: candump prints it as 1A5A5A5A#55
        drv::CanTransport marker(mc);
        const std::uint8_t mark[1] = {0x55};
        bool recording = false;
        for (int i = 0; i < 100 && !recording; ++i) {
            ASSERT_EQ(marker.send({{}, kMarkerId | CAN_EFF_FLAG}, mark), drv::Status::ok);
            std::this_thread::sleep_for(std::chrono::milliseconds(20));
            recording = read_text(log).find("1A5A5A5A#55") != std::string::npos;
        }
        ASSERT_TRUE(recording) << "candump -L " << iface << " recorded nothing";
        play_master(m);
        if (::testing::Test::HasFatalFailure()) return;
        std::this_thread::sleep_for(std::chrono::milliseconds(100));  // the last replies into the log
        EXPECT_EQ(d.stop(), 0);
        EXPECT_EQ(dump.stop(), 0);
    }
    const auto j1 = read_json(json1);
    ASSERT_TRUE(j1.is_object()) << json1;
    const std::string text = read_text(log);
    const auto by_sender = frames_by_sender(text);
    ASSERT_GT(by_sender.count("master"), 0u) << text;
    ASSERT_GT(by_sender.count("module"), 0u) << text;
    ASSERT_GT(by_sender.count("other"), 0u) << text;

    // ---- replay onto a fresh daemon ----
    {
        auto d = start_daemon(iface, json2);
        ASSERT_GT(d.pid, 0);
        {
            Master m(iface);
            ASSERT_TRUE(m.wait_ready()) << "the second vdc-moduled did not answer DISCOVERY on " << iface;
        }
        const auto [rc, out] =
            test::command_output(std::string(VDC_REPLAY_BIN) + " --candump " + log + " -i can:" + iface +
                                 " --timed --priority 20 --json " + rjson + " && cat " + rjson);
        EXPECT_EQ(rc, 0) << out;
        std::printf("%s", out.c_str());  // the replay's log line and report, for the test's output
        std::this_thread::sleep_for(std::chrono::milliseconds(100));
        EXPECT_EQ(d.stop(), 0);
    }
    const auto r = read_json(rjson);
    ASSERT_TRUE(r.is_object()) << rjson;
    // Per message, by type (the default: the master's), comes out as per frame by function.
    EXPECT_EQ(r["format"], "candump");
    EXPECT_EQ(r["pacing"], "timed");
    EXPECT_EQ(r["records"], by_sender.at("master") + by_sender.at("module") + by_sender.at("other"));
    EXPECT_EQ(r["sent"], by_sender.at("master"));
    EXPECT_EQ(r["errors"], 0);
    EXPECT_EQ(r["skipped_by_reason"]["type"], by_sender.at("module"));
    EXPECT_EQ(r["skipped_by_reason"]["not_vdc"], by_sender.at("other"));
    // 1 DISCOVERY_REQUEST, 1 CONFIGURE, ENABLE and DISABLE, the cycles; frames by the segments.
    EXPECT_EQ(r["messages_sent"], 1 + 1 + 2 + 2 * kCycles);
    const Segments seg = segments_of(mode);
    EXPECT_EQ(r["sent_by_type"]["A_REQUEST"], kCycles * seg.a_request);
    EXPECT_EQ(r["sent_by_type"]["D"], kCycles * seg.d);
    EXPECT_EQ(r["sent_by_type"]["STATE_COMMAND"], 2 * seg.state_command);
    EXPECT_EQ(r["sent_by_type"]["DISCOVERY_REQUEST"], seg.discovery);
    EXPECT_GE(r["sent_by_type"]["CONFIGURE"], 1);

    const auto j2 = read_json(json2);
    ASSERT_TRUE(j2.is_object()) << json2;
    EXPECT_EQ(j1["state"], "configured");
    EXPECT_EQ(j2["state"], j1["state"]);
    EXPECT_EQ(j1["counters"]["torque_commands"], kCycles);
    EXPECT_EQ(j1["counters"]["a_requests"], kCycles);
    EXPECT_EQ(j1["counters"]["d_received"], kCycles);
    // Every counter alike but "frames": the DISCOVERYs that waited for each daemon differ.
    for (const auto& [name, v] : j1["counters"].items()) {
        if (name == "frames") continue;
        EXPECT_EQ(j2["counters"][name], v) << "counter " << name;
    }
    const double q1 = j1["joint"]["position"], v1 = j1["joint"]["velocity"];
    EXPECT_NE(v1, 0.0);
    EXPECT_EQ(j2["joint"]["position"].get<double>(), q1);  // exactly: the same torques, in the same order
    EXPECT_EQ(j2["joint"]["velocity"].get<double>(), v1);
    EXPECT_EQ(j2["joint"]["last_torque"], j1["joint"]["last_torque"]);
    for (const auto& f : {log, json1, json2, rjson}) std::remove(f.c_str());
}

}  // namespace

TEST(ReplayCan, ACandumpLogOfTheMasterOnCanFdDrivesAFreshDaemonThroughTheSameTorques) {
    record_and_replay(env_or("VDC_CAN_FD_IF", "vcan0"), p::CanMode::fd);
}
TEST(ReplayCan, ACandumpLogOfTheMasterOnClassicCanDrivesAFreshDaemonThroughTheSameTorques) {
    record_and_replay(env_or("VDC_CAN_CLASSIC_IF", "vcan1"), p::CanMode::classic);
}
