// End-to-end hardware-in-the-loop tests: vdc-hil with the real vdc-sim-arm, vdc-moduled and
// vdc-master over network namespaces and a bridge (docs/hil.md). Root only.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "debris.hpp"
#include "naming.hpp"
#include "process.hpp"
#include "summary.hpp"

namespace {
namespace fs = std::filesystem;
using nlohmann::json;

constexpr double rate_hz = 1000.0;
constexpr double period_s = 1.0 / rate_hz;

struct HilRun {
    pid_t pid = -1;
    vdc::hil::ExitStatus status;
    json report;
    std::string output;
};

// Runs vdc-hil with `args` (plus --json and a test-unique bridge) as a child whose pid we know,
// so the teardown check can look for exactly that run's namespaces, links, shm and processes.
// The runs' directories (report, output, --keep-logs): removed after a passing test, kept for
// a failing one (the fixture says where).
std::vector<std::string> g_run_dirs;

HilRun run_hil(const std::string& tag, std::vector<std::string> args) {
    const std::string dir = (fs::temp_directory_path() / ("vdc-hil-test-" + std::to_string(::getpid()) + "-" + tag)).string();
    fs::remove_all(dir);
    fs::create_directories(dir);
    g_run_dirs.push_back(dir);
    const std::string json_path = dir + "/report.json", out_path = dir + "/output.txt";
    // A bridge of our own: the tests may run next to a user's `./vdcbus demo` on vdcbr0.
    const std::string bridge = "vdct" + std::to_string(::getpid() % 1000000);
    std::vector<std::string> argv{VDC_HIL_BIN, "--json", json_path, "--bridge", bridge, "--keep-logs", dir + "/logs"};
    argv.insert(argv.end(), args.begin(), args.end());
    vdc::hil::Child child("vdc-hil", argv, out_path);
    child.start();
    HilRun r;
    r.pid = child.pid();
    // Wait for it; a run that hangs is stopped (SIGTERM: vdc-hil then tears down) and fails.
    const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(80);
    while (!child.poll() && std::chrono::steady_clock::now() < until)
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
    EXPECT_TRUE(child.poll().has_value()) << "vdc-hil did not finish within 80 s";
    r.status = child.stop(std::chrono::milliseconds(30'000));
    r.report = vdc::hil::read_json_file(json_path);
    r.output = child.log_tail(60);
    // Clean teardown, checked independently of the report's own "teardown" field.
    const vdc::hil::Leftovers left = vdc::hil::scan_leftovers(r.pid);
    EXPECT_TRUE(left.empty()) << "run " << r.pid << " left: " << left.describe();
    EXPECT_FALSE(fs::exists("/sys/class/net/" + bridge)) << "bridge " << bridge << " left behind";
    EXPECT_FALSE(fs::exists("/dev/shm/" + vdc::hil::shm_name(r.pid)));
    std::error_code ec;
    for (const auto& e : fs::directory_iterator("/run/netns", ec))
        EXPECT_NE(e.path().filename().string().rfind(vdc::hil::run_prefix(r.pid) + "-", 0), 0u) << e.path();
    return r;
}

class Hil : public ::testing::Test {
protected:
    void SetUp() override {
        // Fails, not skips: where these tests are built, root is what they need to run.
        if (::geteuid() != 0) GTEST_FAIL() << "hil tests need root (network namespaces, veth, bridge); run as root";
    }
    void TearDown() override {
        for (const std::string& d : g_run_dirs) {
            if (HasFailure())
                std::cout << "logs of the failed run kept in " << d << "\n";
            else
                fs::remove_all(d);
        }
        g_run_dirs.clear();
    }
};

// 3 modules, 2 s of the standard trajectory with the exact model, lock-step arm clock: the
// arm advances one period only when every module's torque for that cycle has arrived (or,
// for a cycle whose D never came, after a 2-period timeout that it counts as a missed
// command), so what is checked is the control, not the scheduling of the arm.
TEST_F(Hil, ShortRunTracksAndTearsDown) {
    const double duration = 2.0;
    // vdc-hil's defaults throughout (shared module host, the programs' hold and watchdog).
    HilRun r = run_hil("short", {"--modules", "3", "--clock", "lockstep", "--rate", "1000", "--duration", "2",
                                 "--controller", "vdc", "--profile", "compact16", "--trajectory", "standard"});
    ASSERT_TRUE(r.status.ok()) << r.status.text() << "\n" << r.output;
    ASSERT_TRUE(r.report.is_object()) << r.output;
    for (const char* const* k = vdc::hil::required_summary_keys(); *k; ++k)
        EXPECT_TRUE(r.report.contains(*k) && !r.report[*k].is_null()) << "missing " << *k;
    EXPECT_EQ(r.report["modules"], 3);
    EXPECT_EQ(r.report["controller"], "vdc");
    EXPECT_EQ(r.report["profile"], "compact16");
    // The master runs rate·duration cycles; 1 % + 2 allows for how the last cycle is counted
    // and for a start/stop cycle, not for lost time (the loop is on absolute deadlines).
    const double cycles = r.report["cycles"].get<double>();
    EXPECT_NEAR(cycles, rate_hz * duration, 0.01 * rate_hz * duration + 2.0);
    // The standard trajectory: q = q0 + A(1 − cos ωt), A = 0.1 rad·min(1, 6/n)² = 0.1 rad here
    // (docs/trajectories.md). With the exact model VDC's error is the quantisation of
    // compact16 plus the filtered q̇ lag, orders of magnitude below A (seen: ~1e-5 rad); 10 %
    // of A is a bound that a controller that does not track misses by far (one that holds q0
    // has an RMS of 1.33 A over these 2 s: joint 1 swings from 0 to 2A).
    const double amplitude = 0.1;
    EXPECT_LT(r.report["tracking_rms_rad"].get<double>(), 0.10 * amplitude);
    EXPECT_LT(r.report["tracking_max_rad"].get<double>(), 0.25 * amplitude);
    EXPECT_TRUE(r.report["teardown"]["clean"].get<bool>()) << r.report["teardown"].dump();
    EXPECT_TRUE(r.report["failure"].is_null()) << r.report["failure"];
    // The arm really moved under the daemons' torques (it is not the master's own model).
    ASSERT_TRUE(r.report["arm"].is_object());
    EXPECT_EQ(r.report["arm"]["clock"], "lockstep");
    // Lock-step: one arm step per master cycle, give or take: steps before the master's first
    // cycle (each module's torque while the master enables the arm; 0-4 seen), the last
    // cycles, whose torques reach the arm after vdc-hil has stopped it, and one master cycle
    // without a step each time a module that got a step ahead falls back in step
    // (SimulatedJoint's quarter-period read wait; 0-7 per 2000 cycles seen): 20 cycles.
    // Beyond those, a step on the arm's command timeout (a cycle whose D the master gave up
    // on) lasts at most the 2-period timeout, so it costs at most 2 master cycles; there are
    // at most Σ missed_commands such steps. A stalled arm, or one stepping on its timeout
    // every cycle, is far out of [cycles − 20 − 2·Σ missed, cycles + 10].
    const double arm_cycles = r.report["arm"]["cycles"].get<double>();
    double missed_total = 0.0;
    for (const auto& missed : r.report["arm"]["missed_commands"]) missed_total += missed.get<double>();
    EXPECT_GE(arm_cycles, cycles - 20.0 - 2.0 * missed_total) << r.report["arm"].dump();
    EXPECT_LE(arm_cycles, cycles + 10.0);
    // A step without a module's torque happens only for a cycle whose D the master gave up on
    // (seen: 0-16 per module in 2000 cycles on this VM); 2 % of the cycles bounds that well
    // below what a desynchronised chain gives (every step after the desync, i.e. most of them).
    for (const auto& missed : r.report["arm"]["missed_commands"])
        EXPECT_LE(missed.get<double>(), 0.02 * cycles) << r.report["arm"].dump();
}

// Module 2 dies 1 s into the run: the master must stop the arm, exit 1 and name the module,
// and every surviving module must switch its torque off. Real-time arm: in lock-step the arm
// would wait for the dead module's torque, the survivors' lock-step reads would wait for the
// arm, and every module would go silent at once, so the master could rightly name any of them.
void expect_module_2_lost(const HilRun& r) {
    EXPECT_EQ(r.status.exited ? r.status.code : -1, 1) << r.status.text() << "\n" << r.output;
    ASSERT_TRUE(r.report.is_object()) << r.output;
    // The module was really killed (the arm was enabled for 1 s first), and the master's stop
    // is the loss of its replies, not some earlier fault.
    ASSERT_TRUE(r.report["fault_injection"]["module_kills"][0]["killed_at_s"].is_number())
        << "the module was never killed: " << r.report["master_output_tail"];
    ASSERT_TRUE(r.report["master_exit"].is_object()) << r.report.dump(2);
    EXPECT_EQ(r.report["master_exit"].value("exit_code", -1), 1) << r.report["master_output_tail"];
    const std::string reason = r.report["stopped_reason"].is_string() ? r.report["stopped_reason"].get<std::string>() : "";
    const std::string lost = r.report["lost_module"].is_string() ? r.report["lost_module"].get<std::string>() : "";
    EXPECT_EQ(lost, "m2") << "stopped_reason: " << reason << "\nmaster output: " << r.report["master_output_tail"];
    EXPECT_NE(reason.find("m2"), std::string::npos) << reason;
    EXPECT_NE(reason.find("lost"), std::string::npos) << reason;
    EXPECT_NE(r.report["master_output_tail"].get<std::string>().find("m2"), std::string::npos)
        << r.report["master_output_tail"];
    // The master stopped the arm: the surviving modules were switched off (each went from
    // enabled to disabled at the arm) long before the planned 3 s were over.
    ASSERT_TRUE(r.report["arm"].is_object());
    for (int k : {0, 2}) EXPECT_GE(r.report["arm"]["torque_off"][k]["events"].get<int>(), 1) << "module " << k + 1;
    EXPECT_TRUE(r.report["teardown"]["clean"].get<bool>()) << r.report["teardown"].dump();
}

// Shared host (the default): module 2's node is closed inside the host, the others run on.
TEST_F(Hil, KilledModuleInSharedHostStopsTheArmAndIsNamed) {
    HilRun r = run_hil("node", {"--modules", "3", "--clock", "realtime", "--rate", "1000", "--duration", "3",
                                "--kill-module", "2@1.0"});
    expect_module_2_lost(r);
    EXPECT_EQ(r.report["daemons"], "shared");
    ASSERT_TRUE(r.report["module_diagnostics"].is_array());
    ASSERT_EQ(r.report["module_diagnostics"].size(), 3u);
    EXPECT_TRUE(r.report["module_diagnostics"][1]["closed_in_host"].get<bool>());
    EXPECT_FALSE(r.report["module_diagnostics"][0]["closed_in_host"].get<bool>());
    // One process served all three nodes: one module-host entry, and it exited cleanly.
    int hosts = 0;
    for (const auto& p : r.report["processes"])
        if (p["role"] == "module-host") {
            ++hosts;
            EXPECT_EQ(p["status"].value("exit_code", -1), 0) << p.dump();
        }
    EXPECT_EQ(hosts, 1);
}

// One daemon per module (real-hardware topology): module 2's daemon is SIGKILLed.
TEST_F(Hil, KilledDaemonStopsTheArmAndIsNamed) {
    HilRun r = run_hil("daemon", {"--daemons", "per-module", "--modules", "3", "--clock", "realtime", "--rate",
                                  "1000", "--duration", "3", "--kill-module", "2@1.0"});
    expect_module_2_lost(r);
    EXPECT_EQ(r.report["daemons"], "per-module");
}

// 12 modules at 1 kHz for 5 s at the defaults: functional bounds (every cycle completed, every
// module answering, no more lost than the bare bus loses in the same run); the timing figures
// are the benchmark report's (docs/results.md).
TEST_F(Hil, TwelveModulesOneKilohertzCompletes) {
    const double duration = 5.0;
    HilRun r = run_hil("twelve", {"--modules", "12", "--rate", "1000", "--duration", "5"});
    ASSERT_TRUE(r.status.ok()) << r.status.text() << "\n" << r.output;
    ASSERT_TRUE(r.report.is_object()) << r.output;
    EXPECT_TRUE(r.report["stopped_reason"].is_null()) << r.report["stopped_reason"];
    const double cycles = r.report["cycles"].get<double>();
    EXPECT_NEAR(cycles, rate_hz * duration, 0.01 * rate_hz * duration + 2.0);
    // Two replies (A and C) per module per cycle. A reply is lost when it is late, and how
    // many are late is the machine's (the VM delays ~1 % of wake-ups by > 500 µs, and a CI run
    // saw the bare bus, with no work at all, lose 3.5 % of its replies in the floor measured
    // just before). So the bounds are functional, against that same-run floor: every module
    // answers (a module that is dead or cannot keep up loses most of its replies), and the
    // stack loses at most 3 points more than the bare bus did.
    const double replies = 2.0 * cycles;
    for (const auto& [name, n] : r.report["lost_replies"]["per_module"].items())
        EXPECT_LE(n.get<double>(), 0.10 * replies) << name << " " << r.report["lost_replies"].dump();
    ASSERT_TRUE(r.report["floor"].is_object()) << r.report.value("floor_error", std::string{});
    const json& fl = r.report["floor"]["four_exchanges"];
    const double floor_lost = fl["lost_replies"].get<double>() / (2.0 * 12.0 * fl["cycles"].get<double>());
    const double lost = r.report["lost_replies"]["total"].get<double>() / (12.0 * replies);
    EXPECT_LE(lost, floor_lost + 0.03) << "floor lost " << floor_lost << "; " << r.report["lost_replies"].dump();
    EXPECT_TRUE(r.report["teardown"]["clean"].get<bool>()) << r.report["teardown"].dump();
}

// The master is SIGKILLed 1 s into the run: every module's watchdog must switch its torque off
// within its watchdog time, measured by the virtual arm (last torque command → zero applied).
TEST_F(Hil, KilledMasterModulesDropTorqueWithinWatchdog) {
    // vdc-hil's defaults: the modules' watchdog is vdc-moduled's own default, 50 periods.
    const int watchdog_periods = 50;
    HilRun r = run_hil("master", {"--modules", "3", "--clock", "realtime", "--rate", "1000", "--duration", "3",
                                  "--kill-master-at", "1.0"});
    ASSERT_EQ(r.report["watchdog_periods"], watchdog_periods);
    ASSERT_TRUE(r.report.is_object()) << r.output;
    ASSERT_TRUE(r.report["fault_injection"]["master_kill"].is_object()) << r.report.dump(2);
    ASSERT_TRUE(r.report["fault_injection"]["master_kill"]["at_s"].is_number()) << r.report["master_output_tail"];
    EXPECT_TRUE(r.report["master_exit"].is_object() && r.report["master_exit"].value("signal", 0) == 9)
        << "the master ended before it was killed: " << r.report["master_output_tail"];
    // Bound: the watchdog's periods, + 1 period because a daemon notices the silence at its
    // next wait deadline, + 10 ms of scheduling slack: this kernel is not PREEMPT_RT (HZ=250,
    // cyclictest max of several ms on this machine kind, docs/design-notes.md) and 2 cores carry the
    // arm, 3 daemons and the build.
    const double bound_s = (watchdog_periods + 1) * period_s + 0.010;
    ASSERT_TRUE(r.report["arm"].is_object()) << r.report.dump(2);
    const json& off = r.report["arm"]["torque_off"];
    ASSERT_EQ(off.size(), 3u);
    for (int k = 0; k < 3; ++k) {
        EXPECT_GE(off[k]["events"].get<int>(), 1) << "module " << k + 1 << " never switched its torque off";
        EXPECT_LE(off[k]["max_last_command_to_zero_s"].get<double>(), bound_s) << "module " << k + 1;
        const json& z = r.report["fault_injection"]["master_kill"]["torque_zero_after_last_command_s"][k];
        ASSERT_TRUE(z.is_number()) << "module " << k + 1 << ": torque not zero at the arm after the master died";
        EXPECT_LE(z.get<double>(), bound_s) << "module " << k + 1;
        // The daemon writes a zero command as it disables, so "last command" above is that
        // one; the watchdog itself is timed from the kill: the last D left at most one period
        // before it, so kill → zero + T bounds last D → zero.
        const json& zk = r.report["fault_injection"]["master_kill"]["torque_zero_after_kill_s"][k];
        ASSERT_TRUE(zk.is_number()) << "module " << k + 1;
        // Only the upper bound is asserted. A lower bound ("not before W periods") cannot be
        // measured from here: vdc-hil (SCHED_OTHER) stamps the kill when its signal call
        // returns, and a run was seen where the master's last D preceded that stamp by 9.4 ms
        // (the torque went off 0.58 ms after the stamp, consistent with W periods after the last D).
        EXPECT_LE(zk.get<double>() + period_s, bound_s) << "module " << k + 1;
    }
    EXPECT_TRUE(r.report["teardown"]["clean"].get<bool>()) << r.report["teardown"].dump();
}

}  // namespace
