// Stalls (vdc-hil --stall-module / --stall-master, docs/hil.md "Stalls"): a process frozen with
// SIGSTOP for N periods, then continued. What the arm must do (docs/master.md "Faults and what
// the arm does"): a stall shorter than the watchdog rides through, with no backlog of D applied;
// one of the watchdog's length or longer stops the arm safely, naming the cause; and a frozen
// daemon cannot hold its joint's torque, because its drive's own watchdog takes it off.
// Shipped defaults: watchdog 50 periods, the master's hold threshold, 1 kHz.
#include <gtest/gtest.h>
#include <unistd.h>

#include <string>
#include <vector>

#include "hil_run.hpp"

using nlohmann::json;
using vdc::test::HilRun;

namespace {

constexpr int kModules = 3;
constexpr double kPeriodS = 1e-3;           // vdc-hil's default rate, 1 kHz
constexpr int kWatchdogPeriods = 50;        // vdc-moduled's default

class Stall : public vdc::test::HilTest {
protected:
    HilRun run_hil(const std::string& tag, const std::vector<std::string>& args) {
        return run(VDC_HIL_BIN, "vdc-stall-test", "vdcs", tag,
                   {"--modules", std::to_string(kModules), "--duration", "3", "--floor-cycles", "0"}, args);
    }
};

const json& counters(const HilRun& r, int k) {
    const json& m = r.report["module_diagnostics"][static_cast<std::size_t>(k)];
    return m.contains("nodes") ? m["nodes"][0]["counters"] : m["counters"];
}

// The stall as vdc-hil measured it (SIGSTOP to SIGCONT from its SCHED_FIFO thread).
double stalled_s(const HilRun& r) {
    const json& s = r.report["fault_injection"]["stalls"][0];
    EXPECT_TRUE(s["sched_fifo"].get<bool>());
    return s["stalled_s"].get<double>();
}

}  // namespace

// 5 periods, a tenth of the watchdog: the arm rides through. The D frames that waited in the
// frozen daemon's socket for more than a period are not applied (d_too_old): the master sent
// one per period, so of the ~5 queued at least 3 had waited longer than one period on wake-up.
TEST_F(Stall, ADaemonFrozenForFivePeriodsRidesThroughWithoutItsBacklog) {
    HilRun r = run_hil("d5", {"--daemons", "per-module", "--stall-module", "2@1:5"});
    ASSERT_TRUE(r.report.is_object()) << r.output;
    ASSERT_EQ(r.report["watchdog_periods"], kWatchdogPeriods);
    const double s = stalled_s(r);
    EXPECT_GE(s, 5 * kPeriodS);
    EXPECT_LT(s, 5 * kPeriodS + 0.002) << "the stall itself was not what was asked";
    EXPECT_EQ(r.report["exit_code"], 0) << r.report["stopped_reason"] << "\n" << r.output;
    const json& c = counters(r, 1);
    EXPECT_GE(c["d_too_old"].get<int>(), 3) << c.dump();
    for (int k = 0; k < kModules; ++k) EXPECT_EQ(counters(r, k)["watchdog_trips"], 0) << "module " << k + 1;
    EXPECT_EQ(r.report["arm"]["torque_off"][1]["watchdog_trips"], 0);
}

// 50 periods, the watchdog's length: the daemon's own watchdog trips when it runs again (its
// deadline passed while it was frozen), the master sees the fault and stops the arm naming it.
TEST_F(Stall, ADaemonFrozenForTheWatchdogsLengthStopsTheArmNamingTheCause) {
    HilRun r = run_hil("d50", {"--daemons", "per-module", "--stall-module", "2@1:50"});
    ASSERT_TRUE(r.report.is_object()) << r.output;
    EXPECT_GE(stalled_s(r), kWatchdogPeriods * kPeriodS);
    EXPECT_NE(r.report["exit_code"], 0);
    const std::string why = r.report["stopped_reason"].is_string() ? r.report["stopped_reason"].get<std::string>() : "";
    EXPECT_NE(why.find("m2"), std::string::npos) << why;
    EXPECT_EQ(counters(r, 1)["watchdog_trips"], 1) << counters(r, 1).dump();
}

// 100 periods: the daemon is frozen well past its watchdog and cannot enforce it; its drive's
// own watchdog ((W + 1) periods, armed at the configuration) takes the torque off and engages
// the brake while the daemon is still stopped. Bound: (W + 1)·T from the last command, + 10 ms
// for the arm's own tick and scheduling on this non-PREEMPT_RT kernel (as the master-kill test).
TEST_F(Stall, AFrozenDaemonCannotHoldItsTorqueTheDrivesWatchdogTakesItOff) {
    HilRun r = run_hil("d100", {"--daemons", "per-module", "--stall-module", "2@1:100"});
    ASSERT_TRUE(r.report.is_object()) << r.output;
    EXPECT_GE(stalled_s(r), 100 * kPeriodS);
    const json& off = r.report["arm"]["torque_off"][1];
    ASSERT_EQ(off["watchdog_trips"], 1) << off.dump();
    const double trip = off["max_last_command_to_trip_s"].get<double>();
    EXPECT_GE(trip, (kWatchdogPeriods + 1) * kPeriodS);
    EXPECT_LE(trip, (kWatchdogPeriods + 1) * kPeriodS + 0.010);
    EXPECT_NE(r.report["exit_code"], 0);
    // Only the frozen module's drive tripped; the others were stopped by their daemons.
    EXPECT_EQ(r.report["arm"]["torque_off"][0]["watchdog_trips"], 0);
    EXPECT_EQ(r.report["arm"]["torque_off"][2]["watchdog_trips"], 0);
}

// The master frozen for 5 periods: the modules' watchdogs (50) are far away; the run completes.
// Frozen for 50: every module's watchdog trips, torque off, and the master, continued, finds
// its modules in fault and stops naming one of them.
TEST_F(Stall, AMasterFrozenBelowTheWatchdogRidesThroughAndAtItTheModulesStop) {
    HilRun ok = run_hil("m5", {"--stall-master", "1:5"});
    ASSERT_TRUE(ok.report.is_object()) << ok.output;
    EXPECT_LT(stalled_s(ok), 5 * kPeriodS + 0.002);
    EXPECT_EQ(ok.report["exit_code"], 0) << ok.report["stopped_reason"] << "\n" << ok.output;
    for (int k = 0; k < kModules; ++k) EXPECT_EQ(counters(ok, k)["watchdog_trips"], 0) << "module " << k + 1;

    HilRun stop = run_hil("m50", {"--stall-master", "1:50"});
    ASSERT_TRUE(stop.report.is_object()) << stop.output;
    EXPECT_GE(stalled_s(stop), kWatchdogPeriods * kPeriodS);
    EXPECT_NE(stop.report["exit_code"], 0);
    for (int k = 0; k < kModules; ++k) EXPECT_EQ(counters(stop, k)["watchdog_trips"], 1) << "module " << k + 1;
    const std::string why =
        stop.report["stopped_reason"].is_string() ? stop.report["stopped_reason"].get<std::string>() : "";
    EXPECT_NE(why.find("cycle_watchdog"), std::string::npos) << why;
}
