// A short HIL run (vdc-hil, 3 modules, 2 s) captured by an independent capturer, tcpdump on
// vdc-hil's bridge: vdc-dump --summary rebuilds every cycle the master ran and its loss
// counts agree with the master's JSON summary (label hil, root).
#include <gtest/gtest.h>
#include <net/if.h>
#include <nlohmann/json.hpp>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <fcntl.h>
#include <filesystem>
#include <fstream>
#include <set>
#include <thread>

#include "run_tool.hpp"

namespace fs = std::filesystem;
using namespace vdc::dumptest;
using nlohmann::json;

namespace {

pid_t spawn_bg(const std::vector<std::string>& argv, const std::string& log) {
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_addopen(&fa, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_adddup2(&fa, 1, 2);
    std::vector<char*> args;
    for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    pid_t pid = -1;
    if (posix_spawnp(&pid, args[0], &fa, nullptr, args.data(), environ) != 0) pid = -1;
    posix_spawn_file_actions_destroy(&fa);
    return pid;
}

// Waits up to `timeout` for pid; true if it exited (status in *st).
bool wait_for(pid_t pid, std::chrono::milliseconds timeout, int* st) {
    const auto end = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < end) {
        if (::waitpid(pid, st, WNOHANG) == pid) return true;
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    return false;
}

// The interface exists and is administratively up (/sys/class/net/IF/flags has IFF_UP).
bool link_up(const std::string& name) {
    std::ifstream f("/sys/class/net/" + name + "/flags");
    unsigned long flags = 0;
    return f >> std::hex >> flags && (flags & IFF_UP) != 0;
}

// Whatever happens in the test, the child processes end and the temp dir goes.
struct Cleanup {
    std::vector<pid_t> pids;
    fs::path dir;
    ~Cleanup() {
        for (pid_t p : pids) {
            int st = 0;
            if (p > 0 && ::waitpid(p, &st, WNOHANG) == 0) {
                ::kill(p, SIGTERM);  // vdc-hil tears its namespaces and bridge down on SIGTERM
                if (!wait_for(p, std::chrono::seconds(30), &st)) {
                    ::kill(p, SIGKILL);
                    ::waitpid(p, &st, 0);
                }
            }
        }
        if (!dir.empty()) fs::remove_all(dir);
    }
};

TEST(DumpHil, TcpdumpCaptureOfAHilRunAgreesWithTheMaster) {
    if (::geteuid() != 0) GTEST_SKIP() << "needs root (vdc-hil namespaces, bridge, tcpdump)";
    if (run_tool({"tcpdump", "--version"}).exit_code != 0) GTEST_SKIP() << "tcpdump is not installed";
    Cleanup c;
    c.dir = fs::temp_directory_path() / ("vdc_dump_hil_" + std::to_string(::getpid()));
    fs::create_directories(c.dir);
    const std::string bridge = "vdcd" + std::to_string(::getpid() % 10000000);
    const std::string hil_json = (c.dir / "hil.json").string(), cap = (c.dir / "bridge.pcap").string();
    const pid_t hil = spawn_bg({VDC_HIL_BIN, "--modules", "3", "--duration", "2", "--rate", "1000", "--bridge", bridge,
                                "--json", hil_json, "--quiet"},
                               (c.dir / "hil.log").string());
    ASSERT_GT(hil, 0);
    c.pids.push_back(hil);
    // Start the capture as soon as the bridge exists: vdc-hil starts the master only after
    // the arm and the daemons are up (hundreds of ms later).
    int st = 0;
    bool hil_done = false;
    const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(30);
    while (!link_up(bridge) && std::chrono::steady_clock::now() < end) {
        if (::waitpid(hil, &st, WNOHANG) == hil) {
            hil_done = true;
            break;
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    ASSERT_FALSE(hil_done) << "vdc-hil ended before its bridge appeared:\n" << slurp((c.dir / "hil.log").string());
    ASSERT_TRUE(link_up(bridge)) << "bridge " << bridge << " never came up";
    const pid_t tcpdump = spawn_bg({"tcpdump", "--immediate-mode", "-U", "-B", "65536", "-Z", "root", "-i", bridge, "-w", cap, "ether",
                                    "proto", "0x88b5"},
                                   (c.dir / "tcpdump.log").string());
    ASSERT_GT(tcpdump, 0);
    c.pids.insert(c.pids.begin(), tcpdump);
    ASSERT_TRUE(wait_for(hil, std::chrono::seconds(120), &st)) << "vdc-hil did not finish";
    // tcpdump ends by itself when the bridge is deleted; otherwise stop it.
    int tst = 0;
    if (!wait_for(tcpdump, std::chrono::seconds(2), &tst)) {
        ::kill(tcpdump, SIGINT);
        wait_for(tcpdump, std::chrono::seconds(5), &tst);
    }
    // A frame the kernel dropped before tcpdump read it would look like a lost message.
    const std::string tlog = slurp((c.dir / "tcpdump.log").string());
    EXPECT_NE(tlog.find("\n0 packets dropped by kernel"), std::string::npos) << tlog;
    std::ifstream jf(hil_json);
    ASSERT_TRUE(jf.good()) << "no JSON from vdc-hil:\n" << slurp((c.dir / "hil.log").string());
    const json master = json::parse(jf);
    const long cycles = master["cycles"].get<long>();
    ASSERT_GT(cycles, 0) << "the master ran no cycle: " << master["failure"].dump();
    if (!master["failure"].is_null())
        std::cout << "note: vdc-hil reported a failure (the comparison still holds): " << master["failure"] << "\n";

    // vdc-hil runs the master with its default deadlines: A replies due 0.35 period, C replies
    // 0.8 period after its wake-up (vdc-master --a-deadline/--c-deadline; 1 kHz here).
    const RunResult d = run_tool({VDC_DUMP_BIN, "-r", cap, "--summary", "--json", "--a-deadline-us", "350",
                                  "--c-deadline-us", "800"});
    ASSERT_EQ(d.exit_code, 0) << d.err << "\n" << slurp((c.dir / "tcpdump.log").string());
    const json s = json::parse(d.out);
    // Every cycle the master ran is in the capture, each with its A request, none corrupt.
    EXPECT_EQ(s["cycles"].get<long>(), cycles);
    EXPECT_EQ(s["master"]["a_requests"].get<long>(), cycles);
    std::set<std::uint32_t> seen;
    for (const json& pc : s["per_cycle"]) {
        seen.insert(pc["cycle"].get<std::uint32_t>());
        EXPECT_FALSE(pc.contains("cut_by_capture_end")) << "cycle " << pc["cycle"];
    }
    ASSERT_EQ(seen.size(), static_cast<std::size_t>(cycles));
    EXPECT_EQ(*seen.rbegin() - *seen.begin() + 1, static_cast<std::uint32_t>(cycles)) << "cycles are consecutive";
    EXPECT_EQ(s["crc_errors"], 0);
    // Loss: the master counts a reply lost when it is missing at its phase's deadline; the
    // capture sees that as a reply that never came, came after the next phase's frame (the
    // master sends B/D only after the deadline) or after A request + deadline (the master's
    // wake-up precedes its A request). So every capture-lost reply is master-lost; the
    // converse can miss only replies captured just before A request + deadline, within the
    // wake-up → send latency (near_deadline, margin 50 us). Usually the counts are equal.
    const json& names = master["module_names"];
    ASSERT_EQ(names.size(), 3u);
    long near_total = 0;
    for (std::size_t k = 0; k < names.size(); ++k) {
        const std::string name = names[k].get<std::string>();
        const long want = master["lost_replies"]["per_module"].value(name, 0L);
        const json& mod = s["modules"][std::to_string(k + 1)];
        const long got = mod["lost"].get<long>(), near = mod["near_deadline"].get<long>();
        near_total += near;
        EXPECT_LE(got, want) << name << ": the capture shows a loss the master did not count";
        EXPECT_LE(want - got, near) << name << ": master lost " << want << ", capture " << got << ", near deadline " << near;
    }
    std::cout << "lost replies: master " << master["lost_replies"]["total"] << ", capture " << s["lost_replies"]
              << " (near deadline " << near_total << ")\n";
    const long complete = s["complete_cycles"].get<long>();
    EXPECT_LE(complete, cycles);
    if (master["lost_replies"]["total"].get<long>() == 0) EXPECT_EQ(complete, cycles);
    std::cout << "master comm_us p50 " << master["comm_us"]["p50"] << ", capture comm_us p50 " << s["comm_us"]["p50"]
              << "; complete cycles " << complete << " of " << cycles << "\n";
}

}  // namespace
