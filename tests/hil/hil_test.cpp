// End-to-end hardware-in-the-loop tests: vdc-hil with the real vdc-sim-arm, vdc-moduled and
// vdc-master over network namespaces and a bridge (docs/hil.md). Root only.
#include <algorithm>
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "../core/kdl_reference.hpp"
#include "csv_table.hpp"
#include "debris.hpp"
#include "hil_run.hpp"
#include "naming.hpp"
#include "process.hpp"
#include "summary.hpp"
#include "vdcbus/robot/robot_file.hpp"

namespace {
namespace fs = std::filesystem;
using nlohmann::json;

constexpr double rate_hz = 1000.0;
constexpr double period_s = 1.0 / rate_hz;

using vdc::test::HilRun;

// Runs vdc-hil with `args` (plus --json and a test-unique bridge: the tests may run next to a
// user's `./vdcbus demo` on vdcbr0). The runs' directories (report, output, --keep-logs):
// removed after a passing test, kept for a failing one (the fixture says where).
std::vector<std::string> g_run_dirs;

HilRun run_hil(const std::string& tag, std::vector<std::string> args) {
    const std::string dir = (fs::temp_directory_path() / ("vdc-hil-test-" + std::to_string(::getpid()) + "-" + tag)).string();
    g_run_dirs.push_back(dir);
    return vdc::test::run_vdc_hil(VDC_HIL_BIN, dir, "vdct" + std::to_string(::getpid() % 1000000), args);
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

// --auth required: vdc-hil makes the run's bus key, the master and every module tag every
// frame and check every frame they receive. The run completes and tracks as without tags
// (3 modules, 1 kHz, 3 s, the standard trajectory: the same 10 % of A bound as the short run),
// every module ran with the key, and none refused a frame of the run for its tag (a master
// refusing the modules' tags would have lost them: the run would have failed).
TEST_F(Hil, WithTheBusKeyEveryFrameIsTaggedAndTheArmTracks) {
    HilRun r = run_hil("auth", {"--modules", "3", "--rate", "1000", "--duration", "3", "--auth", "required"});
    ASSERT_TRUE(r.status.ok()) << r.status.text() << "\n" << r.output;
    ASSERT_TRUE(r.report.is_object()) << r.output;
    EXPECT_TRUE(r.report["failure"].is_null()) << r.report["failure"];
    EXPECT_EQ(r.report["auth"], "required");
    EXPECT_LT(r.report["tracking_rms_rad"].get<double>(), 0.10 * 0.1);
    ASSERT_EQ(r.report["module_diagnostics"].size(), 3u);
    for (const json& m : r.report["module_diagnostics"]) {
        EXPECT_EQ(m["auth"], "required") << m.dump();
        const json& c = m["counters"];
        EXPECT_EQ(c["auth_no_tag"].get<long>() + c["auth_wrong_key"].get<long>() + c["auth_bad_tag"].get<long>(), 0)
            << c.dump();
        EXPECT_GE(c["torque_commands"].get<double>(), 0.9 * r.report["cycles"].get<double>()) << c.dump();
    }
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

// ---- Recovery: hot swap and master restart (docs/hil.md, "Recovery") ----

const std::string kDemo6 = std::string(VDCBUS_SOURCE_DIR) + "/robots/demo6.yaml";

// The swap's recovery record (kind "swap") of module k, or null.
json swap_record(const json& report, int k) {
    if (!report.contains("recovery") || !report["recovery"].is_array()) return nullptr;
    for (const auto& r : report["recovery"])
        if (r.value("kind", std::string{}) == "swap" && r.value("module", 0) == k) return r;
    return nullptr;
}

bool has_event(const json& events, const std::string& name) {
    if (!events.is_array()) return false;
    for (const auto& e : events)
        if (e.value("event", std::string{}) == name) return true;
    return false;
}

// G(q): KDL's recursive Newton-Euler with q̇ = q̈ = 0 on the robot file's chain (tests/core).
class Gravity {
public:
    explicit Gravity(const vdc::RobotDescription& r)
        : chain_(vdc::test::kdl_chain(r.modules, r.base_mount)),
          rne_(chain_, KDL::Vector(r.gravity.x(), r.gravity.y(), r.gravity.z())),
          n_(chain_.getNrOfJoints()) {}
    std::vector<double> operator()(const std::vector<double>& q) {
        KDL::JntArray jq(n_), zero(n_), tau(n_);
        for (unsigned i = 0; i < n_; ++i) jq(i) = q[i];
        KDL::Wrenches f(chain_.getNrOfSegments(), KDL::Wrench::Zero());
        EXPECT_GE(rne_.CartToJnt(jq, zero, zero, f, tau), 0);
        std::vector<double> out(n_);
        for (unsigned i = 0; i < n_; ++i) out[i] = tau(i);
        return out;
    }

private:
    KDL::Chain chain_;
    KDL::ChainIdSolver_RNE rne_;
    unsigned n_;
};

// From the arm's own log (vdc-sim-arm --cycle-log: t, q1..qn, qd1..qn, tau1..taun, τ = applied): the
// torque with which each joint starts again after the hold, against the static torque that
// holds the pose the brakes held, and the gravity torque's largest change over one period
// before the kill. The static torque is G(q) + c: the arm's drive consumes τ − c (the robot
// file's constant drive offset, docs/sim-arm.md), so a joint at rest is held by G + c, and
// the modules' Step 8 commands exactly that at rest. Measured against G alone the step is c
// (0.02 N·m on every demo6 joint), about 7 × the bound; step_gravity_only keeps that figure.
struct TorqueStep {
    double step = 0.0;               // max over joints |τ_k(first step) − G_k(q_held) − c_k|
    double step_gravity_only = 0.0;  // max over joints |τ_k(first step) − G_k(q_held)|
    double bound = 0.0;  // max over joints and periods before the kill |G_k(q(t+T)) − G_k(q(t))|
    std::vector<double> per_joint_step, per_joint_tau, per_joint_gravity;
    std::size_t kill_row = 0, held_row = 0;
    bool found = false;
};

TorqueStep torque_step_at_resume(const std::string& arm_csv, const vdc::RobotDescription& robot, int swapped) {
    const vdc::hil::CsvTable t = vdc::hil::CsvTable::read(arm_csv);
    const std::size_t n = robot.modules.size();
    std::vector<std::size_t> qc(n), tc(n);
    for (std::size_t k = 0; k < n; ++k) {
        qc[k] = t.column("q" + std::to_string(k + 1));
        tc[k] = t.column("tau" + std::to_string(k + 1));
    }
    auto q = [&](std::size_t r) {
        std::vector<double> v(n);
        for (std::size_t k = 0; k < n; ++k) v[k] = t.at(r, qc[k]);
        return v;
    };
    auto all = [&](std::size_t r, bool nonzero) {
        for (std::size_t k = 0; k < n; ++k)
            if ((t.at(r, tc[k]) != 0.0) != nonzero) return false;
        return true;
    };
    TorqueStep s;
    // Running: every joint driven. The kill: the swapped module's torque goes to zero (its node
    // switches its drive off). The hold: every torque zero (the master's STOP, every brake on).
    std::size_t run = 0;
    while (run < t.rows() && !all(run, true)) ++run;
    std::size_t kill = run;
    while (kill < t.rows() && t.at(kill, tc[static_cast<std::size_t>(swapped - 1)]) != 0.0) ++kill;
    std::size_t held = kill;
    while (held < t.rows() && !all(held, false)) ++held;
    if (run + 2 >= kill || held >= t.rows()) return s;
    s.kill_row = kill;
    s.held_row = held;
    Gravity gravity(robot);
    std::vector<double> g_prev = gravity(q(run));
    for (std::size_t r = run + 1; r < kill; ++r) {
        const std::vector<double> g = gravity(q(r));
        for (std::size_t k = 0; k < n; ++k) s.bound = std::max(s.bound, std::abs(g[k] - g_prev[k]));
        g_prev = g;
    }
    s.per_joint_step.assign(n, 0.0);
    s.per_joint_tau.assign(n, 0.0);
    s.per_joint_gravity.assign(n, 0.0);
    for (std::size_t k = 0; k < n; ++k) {
        std::size_t r = held;
        while (r < t.rows() && t.at(r, tc[k]) == 0.0) ++r;
        if (r >= t.rows()) return s;  // this joint never started again
        const std::vector<double> g = gravity(q(r));
        s.per_joint_tau[k] = t.at(r, tc[k]);
        s.per_joint_gravity[k] = g[k];
        // The law's friction model (seed eq. 21) adds k_c·sgn(q̇_kr). At the resume the pose is
        // still, but q̇_kr = q̇_d + λ(q_d − q) is zero only up to the wire's rounding of q
        // (float32 in full32): its sign is then that of a rounding, and the law commands ±k_c
        // (0.4 N·m here) or nothing. That is the friction compensation of a joint at rest, the
        // same at any start, not a step of the resume; what is judged is the rest.
        const double base = t.at(r, tc[k]) - g[k] - robot.modules[k].drive.offset;
        const double kc = robot.modules[k].drive.coulomb;
        s.per_joint_step[k] = std::min({std::abs(base), std::abs(base - kc), std::abs(base + kc)});
        s.step = std::max(s.step, s.per_joint_step[k]);
        s.step_gravity_only = std::max(s.step_gravity_only, std::abs(t.at(r, tc[k]) - g[k]));
    }
    s.found = true;
    return s;
}

std::string joined(const std::vector<double>& v) {
    std::ostringstream o;
    o.precision(6);
    for (std::size_t i = 0; i < v.size(); ++i) o << (i ? ", " : "") << v[i];
    return o.str();
}

// demo6, standard trajectory, real-time arm: module 3 dies T s after the arm is enabled, a
// spare (serial m3-r1) appears for its chain position 1 s later; the master (defaults: hold on
// loss) holds the arm, admits the spare and, with --auto-resume, runs on from the held pose.
//
// Two runs. The first at vdc-hil's defaults (compact16), 12 s with the swap at 5 s, for the
// hold, brake, spare, resume and tracking. On the real-time arm the tracking error of a VM run
// is mostly its scheduling stalls (a late cycle, a few held replies), so the RMS before the
// kill and the one after the resume are each judged over about 5 s: with the swap at 2 s of
// 8 s, 1 of 7 runs had a stall-free 2 s before (2.0e-5 rad) against 7.0e-5 after.
// The second, 5 s in full32 with the swap at 2 s, for the torque step at the resume:
// compact16 carries D_k and F_kr in steps of 3.05e-3 N·m (docs/protocol.md 4.2), as large as
// the bound (the gravity torque's change over one period, 2.1-5.7e-3 N·m seen), so there the
// check would judge the wire's rounding (one D step, 3.05e-3 N·m, on joint 1 in 2 of 5
// compact16 runs); full32 rounds to ~1e-7 N·m.
TEST_F(Hil, SwapDuringStandardTrajectoryHoldsAndResumes) {
    HilRun r = run_hil("swap", {"--robot", kDemo6, "--clock", "realtime", "--rate", "1000", "--duration", "12",
                                "--swap-module", "3@5:1", "--auto-resume"});
    ASSERT_TRUE(r.report.is_object()) << r.output;
    EXPECT_TRUE(r.status.exited && r.status.code == 0) << r.status.text() << "\n" << r.output;
    EXPECT_EQ(r.report["exit_code"], 0) << r.report["failure"];
    const json rec = swap_record(r.report, 3);
    ASSERT_TRUE(rec.is_object()) << r.report.value("recovery", json()).dump(2) << "\n" << r.report["master_output_tail"];
    std::cout << "swap record: " << rec.dump(2) << "\n";
    ASSERT_TRUE(rec["killed_at_s"].is_number());
    // Held within the master's hold time. Bound (H + 3) periods + 10 ms, H = hold_cycles (the
    // master's default, 50): node 3 stops answering from the next A (≤ 1 period after the kill
    // stamp); the master holds on the (H + 1)-th consecutive miss and STOPs every module in that
    // cycle (H + 1); each node brakes as the STOP arrives (µs, one host thread), and the arm
    // applies zero from its next step (≤ 1 period); vdc-hil sees it on its next 0.5 ms poll
    // (+ 1). The 10 ms are the scheduling slack of this non-PREEMPT_RT kernel, as for the
    // watchdog test above: vdc-hil itself is SCHED_OTHER on 2 shared cores.
    const int hold_cycles = r.report["hold_cycles"].get<int>();
    ASSERT_EQ(hold_cycles, 50);  // the programs' shipped default, never raised here
    const double hold_bound_s = (hold_cycles + 3) * period_s + 0.010;
    ASSERT_TRUE(rec["time_to_hold_s"].is_number()) << rec.dump(2);
    ASSERT_TRUE(rec["time_to_brake_s"].is_number()) << rec.dump(2);
    EXPECT_LE(rec["time_to_hold_s"].get<double>(), hold_bound_s);
    EXPECT_GE(rec["time_to_hold_s"].get<double>(), (hold_cycles - 1) * period_s);  // not before H misses
    EXPECT_LE(rec["time_to_brake_s"].get<double>(), hold_bound_s);
    // The spare was admitted: another serial, and the master logged the change.
    EXPECT_EQ(rec["replacement"], "accepted") << rec.dump(2);
    ASSERT_TRUE(rec["serial_after"].is_string()) << rec.dump(2);
    EXPECT_NE(rec["serial_after"], rec["serial_before"]);
    EXPECT_EQ(rec["serial_before"], "m3");
    EXPECT_EQ(rec["serial_after"], "m3-r1");
    EXPECT_TRUE(has_event(rec["master_events"], "hold"));
    EXPECT_TRUE(has_event(rec["master_events"], "replacement_accepted"));
    // Resumed, after the spare appeared (1 s), and tracking again as well as before the kill.
    ASSERT_TRUE(rec["time_to_resume_s"].is_number()) << rec.dump(2);
    EXPECT_GE(rec["time_to_resume_s"].get<double>(), 1.0);
    EXPECT_TRUE(rec["time_held_s"].is_number());
    ASSERT_TRUE(rec["tracking_rms_before_rad"].is_number() && rec["tracking_rms_after_rad"].is_number()) << rec.dump(2);
    EXPECT_GT(rec["tracking_rms_before_rad"].get<double>(), 0.0);
    // The control's tracking, judged from the master's log: on this VM the raw RMS of a few
    // seconds is its scheduling stalls (a late cycle makes every module's replies late at once:
    // CI saw 361 lost replies in 500 cycles after one resume, spread evenly over the modules,
    // and an RMS 6x the stall-free one before). So cycles within 100 periods of a cycle that
    // lost a reply are left out on both sides (the error of a stall decays as e^(-λt): after
    // 2/λ = 100 periods at λ = 20 it is down to 14 %), as are the held cycles and those from
    // the kill to the hold (the dead module's q is a held value). (200 periods left too few
    // cycles when the machine lost one reply every 100-250 cycles: CI, 364 after the resume.)
    const json& ev = rec["master_events"];
    std::int64_t hold_cycle = -1, resume_cycle = -1;
    for (const auto& e : ev) {
        if (e["event"] == "hold" && hold_cycle < 0) hold_cycle = e["cycle"].get<std::int64_t>();
        if (e["event"] == "resumed") resume_cycle = e["cycle"].get<std::int64_t>();
    }
    ASSERT_GE(hold_cycle, 0);
    ASSERT_GT(resume_cycle, hold_cycle);
    const vdc::hil::CsvTable log = vdc::hil::CsvTable::read(r.logs + "/master.csv");
    const std::size_t c_cycle = log.column("cycle"), c_lost = log.column("lost_replies"), c_held = log.column("held");
    const std::size_t n_mod = 6;
    double sum_before = 0, sum_after = 0;
    std::size_t n_before = 0, n_after = 0;
    std::int64_t last_loss = -1'000'000;
    const std::int64_t kill_cycle = hold_cycle - (hold_cycles + 1);
    for (std::size_t i = 0; i < log.rows(); ++i) {
        const auto cyc = static_cast<std::int64_t>(log.at(i, c_cycle));
        if (log.at(i, c_lost) > 0) last_loss = cyc;
        if (log.at(i, c_held) != 0 || cyc - last_loss <= 100 || (cyc >= kill_cycle && cyc < resume_cycle)) continue;
        double e2 = 0;
        for (std::size_t k = 1; k <= n_mod; ++k) {
            const double e = log.at(i, log.column("q_" + std::to_string(k))) - log.at(i, log.column("q_des_" + std::to_string(k)));
            e2 += e * e;
        }
        (cyc < kill_cycle ? sum_before : sum_after) += e2 / n_mod;
        ++(cyc < kill_cycle ? n_before : n_after);
    }
    ASSERT_GT(n_before, 500u);
    ASSERT_GT(n_after, 500u);
    const double rms_before = std::sqrt(sum_before / n_before), rms_after = std::sqrt(sum_after / n_after);
    std::cout << "tracking RMS, stall-free cycles: before the kill " << rms_before << " rad (" << n_before
              << " cycles), after the resume " << rms_after << " rad (" << n_after << " cycles); raw: "
              << rec["tracking_rms_before_rad"] << " / " << rec["tracking_rms_after_rad"] << "\n";
    EXPECT_LE(rms_after, 2.0 * rms_before);
    EXPECT_TRUE(rec["time_to_tracking_s"].is_number()) << rec.dump(2);
    EXPECT_GT(r.report.value("held_cycles", 0), 0) << "the master's held_cycles";
    EXPECT_TRUE(r.report["teardown"]["clean"].get<bool>()) << r.report["teardown"].dump();

    // No torque step at the resume: every joint starts again with the static torque of the
    // pose its brake held (gravity + the drive offset), to within what gravity itself changes
    // in one period of the motion. The same run in full32 (above).
    HilRun f = run_hil("swap32", {"--robot", kDemo6, "--clock", "realtime", "--rate", "1000", "--duration", "5",
                                  "--profile", "full32", "--swap-module", "3@2:1", "--auto-resume"});
    ASSERT_TRUE(f.report.is_object()) << f.output;
    EXPECT_EQ(f.report["exit_code"], 0) << f.report["failure"];
    const json rec32 = swap_record(f.report, 3);
    ASSERT_TRUE(rec32.is_object() && rec32["time_to_resume_s"].is_number()) << f.report.value("recovery", json()).dump(2);
    EXPECT_EQ(rec32["replacement"], "accepted");
    const vdc::RobotDescription robot = vdc::load_robot_file(kDemo6);
    const TorqueStep step16 = torque_step_at_resume(r.logs + "/arm.csv", robot, 3);  // reported, not judged
    std::cout << "compact16 run: torque at resume max |tau - G(q_held) - c| = " << step16.step
              << " N·m, bound " << step16.bound << " N·m\n";
    const TorqueStep step = torque_step_at_resume(f.logs + "/arm.csv", robot, 3);
    ASSERT_TRUE(step.found) << "no kill / hold / resume found in " << f.logs << "/arm.csv";
    std::cout << "full32 run: torque at resume: max |tau - G(q_held) - c| = " << step.step << " N·m (per joint: "
              << joined(step.per_joint_step) << "; tau " << joined(step.per_joint_tau) << "; G "
              << joined(step.per_joint_gravity) << "), max |tau - G(q_held)| = " << step.step_gravity_only
              << " N·m; bound = largest |G(q(t+T)) - G(q(t))| before the kill = " << step.bound << " N·m\n";
    EXPECT_LE(step.step, step.bound);
}

// The spare's module 3 has its tip 1 cm longer than the file's: the master must refuse it,
// name the module, the key and both values, and keep the arm held to the end (exit 1).
TEST_F(Hil, IncompatibleSpareIsRefusedAndTheArmStaysHeld) {
    const std::string dir = (fs::temp_directory_path() / ("vdc-hil-spare-" + std::to_string(::getpid()))).string();
    fs::create_directories(dir);
    const std::string spare = dir + "/spare.yaml";
    {
        std::ifstream in(kDemo6);
        std::stringstream text;
        text << in.rdbuf();
        std::string s = text.str();
        const std::string key = "tip_frame: {xyz: [0.0, 0.0, 0.09]";
        const std::size_t m3 = s.find("- name: m3");
        ASSERT_NE(m3, std::string::npos);
        const std::size_t at = s.find(key, m3);
        ASSERT_NE(at, std::string::npos);
        s.replace(at, key.size(), "tip_frame: {xyz: [0.0, 0.0, 0.1]");
        std::ofstream(spare) << s;
    }
    const vdc::RobotDescription changed = vdc::load_robot_file(spare);
    ASSERT_EQ(changed.modules[2].tip_frame.p.z(), 0.1);  // the one value changed
    HilRun r = run_hil("refuse", {"--robot", kDemo6, "--clock", "realtime", "--rate", "1000", "--duration", "4",
                                  "--swap-module", "3@1:0.5", "--spare-robot", spare, "--auto-resume"});
    fs::remove_all(dir);
    ASSERT_TRUE(r.report.is_object()) << r.output;
    EXPECT_TRUE(r.status.exited && r.status.code == 1) << r.status.text() << "\n" << r.output;
    EXPECT_EQ(r.report["master_exit"].value("exit_code", -1), 1) << r.report["master_output_tail"];
    const json rec = swap_record(r.report, 3);
    ASSERT_TRUE(rec.is_object()) << r.report.value("recovery", json()).dump(2);
    std::cout << "swap record: " << rec.dump(2) << "\n";
    EXPECT_EQ(rec["replacement"], "refused") << rec.dump(2);
    json refused;
    for (const auto& e : rec["master_events"])
        if (e.value("event", std::string{}) == "replacement_refused") refused = e;
    ASSERT_TRUE(refused.is_object()) << rec["master_events"].dump(2);
    EXPECT_EQ(refused["module"], "m3");
    EXPECT_EQ(refused["address"], 3);
    ASSERT_TRUE(refused["field"].is_string());
    EXPECT_NE(refused["field"].get<std::string>().find("tip_frame"), std::string::npos) << refused.dump();
    auto number = [](const json& v) {
        return v.is_number() ? v.get<double>() : v.is_string() ? std::stod(v.get<std::string>()) : NAN;
    };
    EXPECT_EQ(number(refused["expected"]), 0.09) << refused.dump();
    EXPECT_EQ(number(refused["got"]), 0.1) << refused.dump();
    // Held to the end: no resume, and the arm held from the loss to the end of the run.
    EXPECT_FALSE(has_event(r.report["events"], "resumed")) << r.report["events"].dump(2);
    EXPECT_TRUE(rec["time_to_resume_s"].is_null());
    EXPECT_TRUE(rec["time_to_brake_s"].is_number()) << rec.dump(2);
    // Held from the hold (≈ 1.05 s) to the end (4 s): most of the last 2.9 s of cycles.
    EXPECT_GE(r.report.value("held_cycles", 0), static_cast<int>(0.8 * 2.9 * rate_hz)) << r.report.value("held_cycles", 0);
    EXPECT_TRUE(r.report["teardown"]["clean"].get<bool>()) << r.report["teardown"].dump();
}

// The master is SIGKILLed 2 s in and a new one started at once for the remaining time: it must
// take the arm over from the same daemons (RESET of modules whose watchdog faulted them) and
// run it to the end.
TEST_F(Hil, KilledMasterIsReplacedAndTheArmRunsWithNoDaemonRestarted) {
    const double duration = 6.0, restart_at = 2.0;
    HilRun r = run_hil("restart", {"--robot", kDemo6, "--clock", "realtime", "--rate", "1000", "--duration", "6",
                                   "--restart-master-at", "2"});
    ASSERT_TRUE(r.report.is_object()) << r.output;
    EXPECT_TRUE(r.status.exited && r.status.code == 0) << r.status.text() << "\n" << r.output;
    EXPECT_EQ(r.report["master_exit"].value("exit_code", -1), 0) << r.report["master_output_tail"];
    json rec;
    for (const auto& e : r.report["recovery"])
        if (e.value("kind", std::string{}) == "master_restart") rec = e;
    ASSERT_TRUE(rec.is_object()) << r.report["recovery"].dump(2);
    std::cout << "restart record: " << rec.dump(2) << "\n";
    EXPECT_EQ(rec["first_master_exit"].value("signal", 0), 9);
    EXPECT_NE(rec["first_master_pid"], rec["new_master_pid"]);
    ASSERT_TRUE(rec["time_to_running_s"].is_number()) << rec.dump(2);
    // The same one module host served both masters: its pid at the kill is the one that ran to
    // the end and exited 0 on vdc-hil's SIGTERM; no other module process was started.
    int hosts = 0;
    for (const auto& p : r.report["processes"]) {
        if (p["role"] == "daemon") ADD_FAILURE() << "a per-module daemon in a shared-host run: " << p.dump();
        if (p["role"] != "module-host") continue;
        ++hosts;
        ASSERT_EQ(rec["daemon_pids_at_kill"].size(), 1u);
        EXPECT_EQ(p["pid"], rec["daemon_pids_at_kill"][0]);
        EXPECT_EQ(p["status"].value("exit_code", -1), 0) << p.dump();
    }
    EXPECT_EQ(hosts, 1);
    // The new master ran the rest of the run and the arm followed it: cycles for the remaining
    // 4 s (less its start-up: discovery of 0.2 s, the configuration), tracking as in the short
    // run's bound (10 % of A = 0.1 rad), and joint 1 (0.25 Hz) moving through at least A.
    const double cycles = r.report["cycles"].get<double>();
    EXPECT_GE(cycles, 0.8 * rate_hz * (duration - restart_at));
    EXPECT_LE(cycles, rate_hz * (duration - restart_at) + 2.0);
    const double amplitude = 0.1;
    EXPECT_LT(r.report["tracking_rms_rad"].get<double>(), 0.10 * amplitude);
    const vdc::hil::CsvTable log = vdc::hil::CsvTable::read(r.logs + "/master-2.csv");
    const std::size_t q1 = log.column("q_1");
    double lo = INFINITY, hi = -INFINITY;
    for (std::size_t i = 0; i < log.rows(); ++i) {
        lo = std::min(lo, log.at(i, q1));
        hi = std::max(hi, log.at(i, q1));
    }
    EXPECT_GE(hi - lo, amplitude) << "joint 1 under the new master moved " << hi - lo << " rad";
    EXPECT_TRUE(r.report["teardown"]["clean"].get<bool>()) << r.report["teardown"].dump();
}

}  // namespace
