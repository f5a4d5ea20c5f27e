// Floods on the HIL bus (vdc-rogue flood_garbage and flood_foreign, docs/hil.md "A rogue
// station"): 3 modules at the shipped defaults, 5 s runs of vdc-hil whose rogue floods for 3 s at
// 100k frames a second each, random bytes with the protocol's EtherType and well-formed frames
// of a foreign master (the master's A requests copied, B and D of another session, cyclic frames
// from the rogue's own MAC). The modules must never act on them (every torque they applied came
// with a D of the master's), the master must keep its deadlines or stop and say why. Root only:
// fails, not skips, without it.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <iostream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "csv_table.hpp"
#include "hil_run.hpp"

namespace {
namespace fs = std::filesystem;
using nlohmann::json;
using vdc::test::HilRun;

constexpr int kModules = 3;
constexpr double kFloodRate = 100000.0;  // frames a second of each flood
constexpr double kFloodSeconds = 3.0;
// What this 2-vCPU VM (load average 8 from other work) sends, asked for 100k/s each, in 10 s
// runs: one flood alone 80-89k frames/s; both at once 27k, 45k and 85k each in three runs (3 s
// runs of this file: 81-85k each); every batch behind its time, no send refused. The sender is not short
// of CPU (it used 20-30 % of one): each frame to the group MAC is cloned by the bridge to 4 ports
// in softirq, and sendmmsg waits until that work frees its socket's buffer. 90 % of 100k/s each
// is out of this machine's reach; the test asserts 75 % of the lowest it measured, and prints
// what was reached.
constexpr double kMeasuredFps = 27000.0;
constexpr double kTorqueLimit = 11.0;    // limits.torque of demo6's module 1, which --modules 3 copies

class Flood : public vdc::test::HilTest {
protected:
    HilRun run_hil(const std::string& tag, const std::string& auth) {
        // 0.5 s after the first A request the floods start, for 3 s, well inside the 5 s run. The
        // rogue stays SCHED_OTHER and unpinned: a flood needs no timing against the master's frames.
        const std::string rogue = "--attack flood_garbage,flood_foreign --flood-rate " +
                                  std::to_string(static_cast<int>(kFloodRate)) + " --start-after 0.5 --duration " +
                                  std::to_string(kFloodSeconds) + " --seed 7";
        return run(VDC_HIL_BIN, "vdc-flood-test", "vdcf", tag,
                   {"--modules", std::to_string(kModules), "--duration", "5", "--floor-cycles", "0"},
                   {"--auth", auth, "--rogue", rogue});
    }
};

std::uint64_t counter(const json& module, const char* name) { return module["counters"][name].get<std::uint64_t>(); }

// Every reason a module refuses a frame before using anything of it.
constexpr const char* kRefusals[] = {"crc_errors",   "decode_errors",   "wrong_session",  "foreign_source",
                                     "not_addressed", "cycle_not_newer", "stale_cycle",    "auth_no_tag",
                                     "auth_bad_tag",  "auth_wrong_key",  "auth_no_session", "auth_unconfirmed"};

void print_run(const HilRun& r) {
    std::cout << "exit " << r.status.text() << ", tracking_rms_rad " << r.report["tracking_rms_rad"]
              << ", missed_deadlines " << r.report["missed_deadlines"] << ", lost_replies "
              << r.report["lost_replies"].dump() << ", cycles " << r.report["cycles"] << ", stopped_reason "
              << r.report["stopped_reason"] << "\n  rogue: " << r.report["rogue"]["attacks"].dump()
              << "\n  master_side: " << r.report["master_side"].dump() << "\n";
    for (const json& m : r.report["module_diagnostics"]) {
        std::cout << "  " << m["module"].get<std::string>() << ": state " << m["state"];
        for (const char* k : kRefusals) std::cout << " " << k << "=" << m["counters"][k];
        std::cout << " torque_commands=" << m["counters"]["torque_commands"]
                  << " rx_queue_overflows=" << m["transport"]["rx_queue_overflows"] << "\n";
    }
}

// Steps of the arm's truth log with every joint at +limit: the mark of the flood's D frames
// (+90 N·m for every module, which each would clamp to its limit) being applied.
std::size_t forged_torque_steps(const std::string& logs) {
    const auto t = vdc::hil::CsvTable::read(logs + "/arm.csv");
    std::size_t n = 0;
    for (std::size_t r = 0; r < t.rows(); ++r) {
        bool all_plus = true;
        for (int k = 1; k <= kModules; ++k) all_plus = all_plus && t.at(r, t.column("tau" + std::to_string(k))) >= kTorqueLimit - 1e-9;
        if (all_plus) ++n;
    }
    return n;
}

// What both runs must show, with or without the bus key.
void expect_flood_refused(const HilRun& r) {
    ASSERT_TRUE(r.report.is_object()) << r.output;
    print_run(r);
    const json& rg = r.report["rogue"];
    ASSERT_TRUE(rg.is_object());
    EXPECT_EQ(rg["exit"].value("exit_code", -1), 0) << rg.dump(2);
    // The rate, each flood, over the window (kMeasuredFps: why not the 100k/s asked for).
    for (const char* a : {"flood_garbage", "flood_foreign"}) {
        const json& c = rg["attacks"][a];
        ASSERT_TRUE(c.is_object()) << a << " " << rg["attacks"].dump();
        EXPECT_GE(c["active_s"].get<double>(), 0.95 * kFloodSeconds) << a;
        EXPECT_GE(c["achieved_fps"].get<double>(), 0.75 * kMeasuredFps) << a << " " << c.dump();
        EXPECT_LE(c["achieved_fps"].get<double>(), 1.02 * kFloodRate) << a;  // the pacing never overshoots
        EXPECT_NEAR(c["achieved_fps"].get<double>(), c["sent"].get<double>() / c["active_s"].get<double>(), 1.0) << a;
        std::cout << a << ": sent " << c["sent"] << ", send_errors " << c["send_errors"] << ", achieved_fps "
                  << c["achieved_fps"] << "\n";
    }
    const json& foreign = rg["attacks"]["flood_foreign"]["by_kind"];
    for (const auto& [kind, n] : foreign.items()) EXPECT_GT(n.get<std::uint64_t>(), 0u) << kind;

    // The master completed, or stopped and named the cause.
    const bool completed = r.status.ok();
    const std::string why = r.report["stopped_reason"].is_string() ? r.report["stopped_reason"].get<std::string>() : "";
    if (!completed) {
        EXPECT_FALSE(why.empty() && r.report["failure"].is_null()) << r.output;
    }
    EXPECT_TRUE(r.report["missed_deadlines"].is_number()) << r.report.dump();
    EXPECT_TRUE(r.report["lost_replies"]["total"].is_number()) << r.report.dump();
    const auto cycles = r.report["cycles"].get<std::uint64_t>();
    EXPECT_GT(cycles, 1000u);

    // No module acted on a flood frame: it applied at most one torque per master cycle (one D a
    // cycle: the master's), and no arm step carries the flood's +90 N·m in every joint.
    std::uint64_t refused_total = 0;
    for (const json& m : r.report["module_diagnostics"]) {
        EXPECT_LE(counter(m, "torque_commands"), cycles) << m["module"];
        EXPECT_EQ(counter(m, "watchdog_trips") + counter(m, "limit_trips"), 0u) << m["module"];
        std::uint64_t refused = 0;
        for (const char* k : kRefusals) refused += counter(m, k);
        // Each module got the floods' group frames (3 s at >= 20k/s: 60k of flood_foreign, 30k of
        // garbage) but what its socket overflowed with, and refused them.
        EXPECT_GT(refused + m["transport"]["rx_queue_overflows"].get<std::uint64_t>(), 60000u) << m["module"];
        EXPECT_GT(counter(m, "crc_errors") + counter(m, "decode_errors"), 0u) << m["module"];
        EXPECT_GT(counter(m, "cycle_not_newer"), 0u) << m["module"];  // the copied A requests
        refused_total += refused;
    }
    EXPECT_GT(refused_total, 0u);
    EXPECT_EQ(forged_torque_steps(r.logs), 0u);
    EXPECT_TRUE(r.report["teardown"]["clean"].get<bool>()) << r.report["teardown"].dump();
}

// --auth off: the black channel's rules alone. A frame from the rogue's own MAC is a foreign
// station's (foreign_source), one of another session with the master's MAC wrong_session.
TEST_F(Flood, WithoutTheBusKeyFloodedFramesAreRefusedByTheBlackChannel) {
    const HilRun r = run_hil("nokey", "off");
    expect_flood_refused(r);
    for (const json& m : r.report["module_diagnostics"]) {
        EXPECT_GT(counter(m, "foreign_source"), 0u) << m["module"];
        EXPECT_GT(counter(m, "wrong_session"), 0u) << m["module"];
    }
}

// --auth required: the untagged frames of the foreign master are refused on their missing tag
// before anything else; the copies of the master's A requests carry its good tag and are
// refused as a cycle not newer.
TEST_F(Flood, WithTheBusKeyFloodedFramesAreRefusedOnTheirTags) {
    const HilRun r = run_hil("key", "required");
    expect_flood_refused(r);
    for (const json& m : r.report["module_diagnostics"]) EXPECT_GT(counter(m, "auth_no_tag"), 0u) << m["module"];
}

}  // namespace
