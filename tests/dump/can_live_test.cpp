// vdc-dump live on vcan (label can; run by tools/uml/run-can-tests.sh, natively where the
// kernel has vcan, else inside User-Mode Linux). On the interface in VDC_CAN_FD_IF (CAN FD) and
// VDC_CAN_CLASSIC_IF (classic CAN): `vdc-dump -i IF --json -w copy.pcap` and `candump -l` run
// while three cycles of three modules and a segmented DESCRIPTOR_READ_REPLY are sent with
// vdc::drv::CanMessageTransport over CanTransport. vdc-dump must decode every message (type,
// cycle, identifier, values, segment count), `vdc-dump --candump` of candump's log must give the
// same messages, and the summaries of the -w copy and of the log must show the three complete
// cycles with nothing lost.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <fcntl.h>
#include <net/if.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <thread>

#include "run_tool.hpp"
#include "vdcbus/drivers/can_message_transport.hpp"
#include "vdcbus/drivers/can_transport.hpp"
#include "vdcbus/protocol/can.hpp"
#include "vdcbus/protocol/cyclic.hpp"
#include "vdcbus/protocol/management.hpp"

namespace fs = std::filesystem;
using namespace vdc::dumptest;
using nlohmann::json;
namespace proto = vdc::proto;

namespace {

std::string env_or(const char* name, const char* dflt) {
    const char* v = std::getenv(name);
    return v && *v ? v : dflt;
}

// A program running in the background, stdout to a file, in directory `cwd`.
struct Background {
    pid_t pid = -1;
    Background(const std::vector<std::string>& argv, const std::string& out, const std::string& cwd) {
        posix_spawn_file_actions_t fa;
        posix_spawn_file_actions_init(&fa);
        posix_spawn_file_actions_addchdir_np(&fa, cwd.c_str());
        posix_spawn_file_actions_addopen(&fa, 1, out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
        posix_spawn_file_actions_addopen(&fa, 2, (out + ".err").c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
        std::vector<char*> a;
        for (const auto& s : argv) a.push_back(const_cast<char*>(s.c_str()));
        a.push_back(nullptr);
        if (posix_spawnp(&pid, a[0], &fa, nullptr, a.data(), environ) != 0) pid = -1;
        posix_spawn_file_actions_destroy(&fa);
    }
    // SIGINT (both programs finish their files on it), then the exit status.
    int stop() {
        if (pid < 0) return -1;
        ::kill(pid, SIGINT);
        int st = 0;
        ::waitpid(pid, &st, 0);
        pid = -1;
        return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
    }
    ~Background() {
        if (pid > 0) {
            ::kill(pid, SIGKILL);
            ::waitpid(pid, nullptr, 0);
        }
    }
};

std::vector<json> json_lines(const std::string& s) {
    std::vector<json> v;
    std::size_t pos = 0;
    while (pos < s.size()) {
        std::size_t e = s.find('\n', pos);
        if (e == std::string::npos) break;  // a line still being written
        if (e > pos) v.push_back(json::parse(s.substr(pos, e - pos)));
        pos = e + 1;
    }
    return v;
}

// The messages of the run, without the readiness probes (DISCOVERY_REQUEST of cycle 0) and
// without the capture times (the pcap and candump timestamps come from different sockets).
// `brs` too: libpcap 1.10 clears the FD flags byte of live DLT_CAN_SOCKETCAN records (the
// 72-byte record still says FD); candump keeps it.
std::vector<json> messages_of(const std::vector<json>& lines, int* with_brs = nullptr) {
    std::vector<json> v;
    for (json j : lines) {
        if (j.value("type", json()) == "DISCOVERY_REQUEST") continue;
        j.erase("ts");
        j.erase("first_segment_ts");
        if (with_brs && j.value("brs", false)) ++*with_brs;
        j.erase("brs");
        v.push_back(j);
    }
    return v;
}

constexpr std::uint32_t kCycle0 = 500;
constexpr int kCycles = 3;
constexpr std::uint8_t kModules = 3;
double q_of(int a, int k) { return 0.2 * a - 0.03 * k; }
double torque_of(int a, int k) { return -1.5 * a + 0.5 * k; }

void run_on(const std::string& iface, bool fd) {
    if (if_nametoindex(iface.c_str()) == 0) GTEST_SKIP() << "no interface " << iface << " (run through tools/uml/run-can-tests.sh)";
    const proto::CanMode mode = fd ? proto::CanMode::fd : proto::CanMode::classic;
    const fs::path dir = fs::temp_directory_path() / ("vdc_dump_can_" + std::to_string(::getpid()) + (fd ? "_fd" : "_cl"));
    fs::remove_all(dir);
    fs::create_directories(dir);
    const std::string out = (dir / "dump.json").string(), copy = (dir / "copy.pcap").string();

    auto frames = [&] {
        vdc::drv::CanConfig c;
        c.interface = iface;
        c.fd = fd;
        c.bitrate_switch = fd;
        return std::make_unique<vdc::drv::CanTransport>(c);
    };
    vdc::drv::CanMessageTransport master(frames(), mode);
    std::vector<std::unique_ptr<vdc::drv::CanMessageTransport>> modules;
    for (std::uint8_t a = 1; a <= kModules; ++a) modules.push_back(std::make_unique<vdc::drv::CanMessageTransport>(frames(), mode));

    // candump first: it has long bound its socket when vdc-dump answers the probe below.
    Background candump({"candump", "-l", iface}, (dir / "candump.out").string(), dir.string());
    ASSERT_GT(candump.pid, 0) << "candump (can-utils) not found";
    Background dump({VDC_DUMP_BIN, "-i", iface, "--json", "-w", copy}, out, dir.string());
    ASSERT_GT(dump.pid, 0);

    std::vector<std::uint8_t> buf(1024);
    const proto::ProtocolConfig cfg;
    auto send = [&](vdc::drv::Transport& t, const proto::Encoded& e) {
        ASSERT_TRUE(e.ok());
        ASSERT_EQ(t.send({}, std::span(buf).first(e.length)), vdc::drv::Status::ok);
        // Paced like a bus (a few hundred us a message), so that candump, a CAN_RAW socket with
        // the default receive buffer, keeps up inside a slow UML guest.
        std::this_thread::sleep_for(std::chrono::microseconds(300));
    };
    // Readiness: a DISCOVERY_REQUEST every 100 ms until vdc-dump prints one (UML is slow to start).
    bool ready = false;
    for (int i = 0; i < 150 && !ready; ++i) {
        send(master, proto::encode_discovery_request(buf, {0, 0, 1, {}}, proto::Profile::compact16));
        std::this_thread::sleep_for(std::chrono::milliseconds(100));
        ready = slurp(out).find("DISCOVERY_REQUEST") != std::string::npos;
    }
    ASSERT_TRUE(ready) << "vdc-dump printed nothing within 15 s:\n" << slurp(out + ".err");

    int sent = 0;
    for (int k = 0; k < kCycles; ++k) {
        const std::uint32_t cyc = kCycle0 + static_cast<std::uint32_t>(k);
        const proto::MessageContext ctx{cyc, 0x77, 2, {}};
        send(master, proto::encode_a_request(buf, cfg, ctx, 1, kModules));
        for (std::uint8_t a = 1; a <= kModules; ++a) {
            vdc::CommA v;
            v.joint_position = q_of(a, k);
            send(*modules[a - 1], proto::encode_a_reply(buf, cfg, ctx, a, proto::kPkgEnabled, v));
        }
        for (std::uint8_t a = 1; a <= kModules; ++a) {
            const vdc::CommB b[1] = {vdc::CommB{}};
            send(master, proto::encode_b(buf, cfg, ctx, a, b));
        }
        for (std::uint8_t a = 1; a <= kModules; ++a) {
            vdc::CommC v;
            v.required_net_force << 0, 0, 10.0 * a, 0, 0, 0;
            send(*modules[a - 1], proto::encode_c_reply(buf, cfg, ctx, a, proto::kPkgEnabled, v));
        }
        for (std::uint8_t a = 1; a <= kModules; ++a) {
            vdc::CommD v;
            v.projection_torque = torque_of(a, k);
            const vdc::CommD d[1] = {v};
            send(master, proto::encode_d(buf, cfg, ctx, a, d));
        }
        sent += 1 + 4 * kModules;
    }
    // A long message: 230 bytes, 4 CAN FD frames or 33 classic ones.
    const std::string text(200, 'y');
    proto::DescriptorReadReply rep;
    rep.offset = 0;
    rep.total_length = 200;
    rep.chunk = std::span(reinterpret_cast<const std::uint8_t*>(text.data()), text.size());
    send(*modules[1], proto::encode_descriptor_read_reply(buf, {kCycle0 + kCycles, 0x77, 1, {}}, proto::Profile::compact16, 2, rep));
    ++sent;
    const std::size_t segments = proto::can_segment_count(16 + 10 + 200 + 4, mode);

    std::vector<json> live;
    for (int i = 0; i < 100; ++i) {  // everything printed within 10 s
        live = messages_of(json_lines(slurp(out)));
        if (live.size() >= static_cast<std::size_t>(sent)) break;
        std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    EXPECT_EQ(dump.stop(), 0) << slurp(out + ".err");
    // candump ends at once on SIGINT, with what it has read so far, and inside UML it may still
    // be behind: its log is only visible after it exits. Give it time to read the rest.
    std::this_thread::sleep_for(std::chrono::seconds(2));
    EXPECT_EQ(candump.stop(), 0) << slurp((dir / "candump.out.err").string());
    live = messages_of(json_lines(slurp(out)));
    ASSERT_EQ(live.size(), static_cast<std::size_t>(sent)) << slurp(out);

    int a_replies = 0, d_messages = 0;
    for (std::size_t i = 0; i < live.size(); ++i) {
        const json& j = live[i];
        SCOPED_TRACE(j.dump());
        EXPECT_EQ(j["link"], "can");
        EXPECT_EQ(j["event"], "message");
        EXPECT_EQ(j["crc_ok"], true);
        EXPECT_EQ(j["identity_ok"], true);
        EXPECT_EQ(j["fd"], fd);
        if (j["type"] == "A_REPLY") {
            const int a = j["address"], k = j["cycle"].get<int>() - static_cast<int>(kCycle0);
            EXPECT_NEAR(j["packages"][0]["joint_position_rad"].get<double>(), q_of(a, k), 1e-5);
            char id[8];
            std::snprintf(id, sizeof id, "0x%03x", (5u << 7) | static_cast<unsigned>(a));
            EXPECT_EQ(j["can_id"], id);
            ++a_replies;
        }
        if (j["type"] == "D") {
            const int a = j["first"], k = j["cycle"].get<int>() - static_cast<int>(kCycle0);
            EXPECT_NEAR(j["packages"][0]["projection_torque_Nm"].get<double>(), torque_of(a, k), 2e-3);
            ++d_messages;
        }
        if (j["type"] == "DESCRIPTOR_READ_REPLY") {
            EXPECT_EQ(j["segments"], segments);
            EXPECT_EQ(j["body"]["chunk_length"], 200);
            EXPECT_EQ(j["can_id"], "0x402");
        }
    }
    EXPECT_EQ(a_replies, kCycles * kModules);
    EXPECT_EQ(d_messages, kCycles * kModules);

    // candump's log, decoded by vdc-dump: the same messages.
    std::string log;
    for (const auto& e : fs::directory_iterator(dir))
        if (e.path().filename().string().rfind("candump-", 0) == 0) log = e.path().string();
    ASSERT_FALSE(log.empty()) << "candump -l wrote no log in " << dir;
    const RunResult fromlog = run_tool({VDC_DUMP_BIN, "--candump", log, "--json"});
    ASSERT_EQ(fromlog.exit_code, 0) << fromlog.err;
    int with_brs = 0;
    const auto logged = messages_of(json_lines(fromlog.out), &with_brs);
    ASSERT_EQ(logged.size(), live.size());
    EXPECT_EQ(with_brs, fd ? sent : 0);  // every FD segment was sent with BRS
    for (std::size_t i = 0; i < live.size(); ++i) EXPECT_EQ(logged[i], live[i]) << "message " << i;

    // The summaries of the live copy and of the log: three complete cycles, nothing lost.
    for (const std::vector<std::string>& src : {std::vector<std::string>{"-r", copy}, {"--candump", log}}) {
        std::vector<std::string> a{VDC_DUMP_BIN};
        a.insert(a.end(), src.begin(), src.end());
        a.push_back("--summary");
        a.push_back("--json");
        const RunResult r = run_tool(a);
        ASSERT_EQ(r.exit_code, 0) << r.err;
        const json s = json::parse(r.out);
        SCOPED_TRACE(src[0]);
        EXPECT_EQ(s["link"], "can");
        EXPECT_EQ(s["cycles"], kCycles);
        EXPECT_EQ(s["complete_cycles"], kCycles);
        EXPECT_EQ(s["lost_replies"], 0);
        EXPECT_EQ(s["can"]["segment_errors"], 0);
        EXPECT_EQ(s["can"]["identity_mismatch"], 0);
        EXPECT_EQ(s["comm_us"]["n"], kCycles);
        EXPECT_EQ(s["management_messages"].get<int>(), s["vdc_messages"].get<int>() - kCycles * 13);  // probes + the reply
    }
    fs::remove_all(dir);
}

TEST(DumpCan, LiveAndCandumpOnCanFd) { run_on(env_or("VDC_CAN_FD_IF", "vcan0"), true); }
TEST(DumpCan, LiveAndCandumpOnClassicCan) { run_on(env_or("VDC_CAN_CLASSIC_IF", "vcan1"), false); }

}  // namespace
