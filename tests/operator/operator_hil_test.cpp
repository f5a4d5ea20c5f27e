// The operator tools beside a running arm (label hil, needs root): vdc-hil runs 3 modules at the
// shipped defaults with the master's --status-socket; while it cycles, vdc-ctl status reads the
// master's live status, vdc-scan (in the master's namespace, on its interface) lists exactly the
// three modules, enabled and owned by that master, and vdc-ctl refuses to send DISABLE while the
// master cycles. The run must still end well: a scan does not disturb the session.
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <thread>

#include "command_output.hpp"

extern char** environ;

namespace {

struct Process {
    pid_t pid = -1;
    explicit Process(const std::vector<std::string>& args) {
        std::vector<char*> argv;
        for (const auto& s : args) argv.push_back(const_cast<char*>(s.c_str()));
        argv.push_back(nullptr);
        if (posix_spawn(&pid, argv[0], nullptr, nullptr, argv.data(), environ) != 0) pid = -1;
    }
    int wait() {
        int st = 0;
        if (pid > 0) ::waitpid(pid, &st, 0);
        pid = -1;
        return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
    }
    ~Process() {
        if (pid > 0) {
            ::kill(pid, SIGINT);
            wait();
        }
    }
};

nlohmann::json parse(const std::string& s) { return nlohmann::json::parse(s, nullptr, false); }

}  // namespace

TEST(OperatorHil, ScanAndStatusBesideARunningMasterDisturbNothing) {
    if (::geteuid() != 0) GTEST_FAIL() << "needs root (vdc-hil)";
    const std::string tag = std::to_string(::getpid() % 100000);
    const std::string sock = "/tmp/vdc-op-" + tag + ".sock", json = "/tmp/vdc-op-hil-" + tag + ".json";
    Process hil({VDC_HIL_BIN, "--modules", "3", "--duration", "8", "--bridge", "vdcop" + tag, "--status-socket", sock,
                 "--json", json, "--floor-cycles", "0"});
    ASSERT_GT(hil.pid, 0);
    const std::string ns = "vdc" + std::to_string(hil.pid) + "-m";

    // Wait until the master cycles (its status says running, a second of cycles logged).
    nlohmann::json status;
    for (int i = 0; i < 300; ++i) {
        const auto [rc, out] = vdc::test::command_output("(" + std::string(VDC_CTL_BIN) + " status --socket " + sock +
                                                         " --json - 2>/dev/null)");
        if (rc == 0) {
            status = parse(out);
            if (status.is_object() && status.value("phase", "") == "running" &&
                status.value("cycles_logged", 0) > 1000)
                break;
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    ASSERT_TRUE(status.is_object()) << "no status from " << sock;
    ASSERT_EQ(status["phase"], "running") << status.dump(2);
    ASSERT_EQ(status["modules"].size(), 3u);
    std::set<std::string> stations;
    for (const auto& m : status["modules"]) {
        EXPECT_EQ(m["state"], "enabled") << m.dump();
        EXPECT_EQ(m["faults"], "none");
        stations.insert(m["station"].get<std::string>());
    }
    EXPECT_GT(status["comm_us"]["p50"].get<double>(), 0.0);
    EXPECT_LE(status["comm_us"]["p50"].get<double>(), status["comm_us"]["p99"].get<double>());
    EXPECT_EQ(status["window_cycles"].get<int>(), std::min(10000, status["cycles_logged"].get<int>() -
                                                                     status["held_cycles"].get<int>()));
    // The text form for a person.
    auto [rc, out] = vdc::test::command_output(std::string(VDC_CTL_BIN) + " status --socket " + sock);
    EXPECT_EQ(rc, 0) << out;
    EXPECT_NE(out.find("master: running"), std::string::npos) << out;

    // vdc-scan on the master's own interface: exactly the master's three modules, enabled,
    // owned by this station (the master's MAC), in session; the master seen cycling.
    // (stdout alone: the JSON; the messages on stderr are dropped)
    std::tie(rc, out) = vdc::test::command_output("(ip netns exec " + ns + " " + VDC_SCAN_BIN +
                                                  " --bus eth:vdcbus0 --json - --expect 3 2>/dev/null)");
    ASSERT_EQ(rc, 0) << out;
    const auto scan = parse(out);
    ASSERT_TRUE(scan.is_object()) << out;
    EXPECT_EQ(scan["master_cycling"], true);
    ASSERT_EQ(scan["modules"].size(), 3u);
    std::set<std::string> scanned, serials;
    for (const auto& m : scan["modules"]) {
        scanned.insert(m["station"].get<std::string>());
        serials.insert(m["serial"].get<std::string>());
        EXPECT_EQ(m["diagnostics"]["state"], "enabled") << m.dump();
        EXPECT_EQ(m["diagnostics"]["owned"], true);
        EXPECT_EQ(m["diagnostics"]["owner"], scan["station"]);
        EXPECT_EQ(m["diagnostics"]["faults"], "none");
        EXPECT_EQ(m["diagnostics"]["watchdog_periods"], 50);
        EXPECT_GT(m["diagnostics"]["counters"]["a_replies"].get<int>(), 1000);
    }
    EXPECT_EQ(scanned, stations);
    EXPECT_EQ(serials.size(), 3u);
    for (const char* s : {"m1", "m2", "m3"}) EXPECT_EQ(serials.count(s), 1u) << s;  // vdc-hil's serials: the names

    // DISABLE while the master cycles: refused by the tool, nothing sent.
    std::tie(rc, out) = vdc::test::command_output("ip netns exec " + ns + " " + VDC_CTL_BIN +
                                                  " --bus eth:vdcbus0 --module all disable");
    EXPECT_EQ(rc, 1) << out;
    EXPECT_NE(out.find("a master is cycling"), std::string::npos) << out;

    // The run ends well: every cycle ran, nobody was held or lost.
    EXPECT_EQ(hil.wait(), 0);
    std::ifstream in(json);
    ASSERT_TRUE(in) << json;
    const auto j = nlohmann::json::parse(in);
    EXPECT_EQ(j["stopped_reason"], nullptr) << j["stopped_reason"];
    EXPECT_EQ(j["held_cycles"], 0);
    EXPECT_EQ(j["cycles"], 8000);
    std::remove(json.c_str());
}
