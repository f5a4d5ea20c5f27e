// A rogue station on the HIL bridge (vdc-hil --rogue, tools/vdc_rogue, docs/hil.md "A rogue
// station"): 3 modules at the shipped defaults, each test two short runs of vdc-hil. The first
// run's rogue only listens and records the master's frames (the run is the baseline, and its
// capture is "the previous session"); the second's attacks for 2 s: garbage, bad CRCs, a D
// spoofed with the master's MAC right after the master's B (untagged, and tagged with a wrong
// key), D frames of the same run replayed, module 2's A reply forged with its MAC, and the first
// run's frames sent as the current master's. With the bus key every one is refused, counted by
// reason, and the arm never sees a forged torque; without it the forged A reply is taken and the
// master stops the arm on its following-error limit. Root only: fails, not skips, without it.
#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "csv_table.hpp"
#include "debris.hpp"
#include "hil_run.hpp"
#include "naming.hpp"
#include "process.hpp"
#include "summary.hpp"

namespace {
namespace fs = std::filesystem;
using nlohmann::json;

constexpr double kTorqueLimit = 11.0;   // limits.torque of demo6's module 1, which --modules 3 copies
constexpr double kAmplitude = 0.1;      // the standard trajectory's A for 3 modules
constexpr double kForgedTorque = 90.0;  // vdc-rogue --torque: the spoofed D's value, 8x the limit
constexpr double kForgedPosition = 1.0; // vdc-rogue --position: the forged A reply's q of module 2
constexpr int kModules = 3;

using vdc::test::HilRun;

std::string test_dir(const std::string& tag) {
    const std::string d = (fs::temp_directory_path() / ("vdc-rogue-test-" + std::to_string(::getpid()) + "-" + tag)).string();
    return d;
}

// vdc-hil with `args` at this file's size (3 modules, 3 s, no floor), its own bridge; the
// run's namespaces (the rogue's too), links, shm and processes must be gone afterwards.
HilRun run_hil(const std::string& dir, std::vector<std::string> args) {
    vdc::test::test_run_dirs().push_back(dir);
    std::vector<std::string> all{"--modules", std::to_string(kModules), "--duration", "3", "--floor-cycles", "0"};
    all.insert(all.end(), args.begin(), args.end());
    return vdc::test::run_vdc_hil(VDC_HIL_BIN, dir, "vdcr" + std::to_string(::getpid() % 1000000), all);
}

class Rogue : public vdc::test::HilTest {};

// The rogue reacts to the master's B at once, as a station with a computer of its own would:
// SCHED_FIFO 85 on CPU 1, above the master there (80), so it runs as soon as the master's B is
// on the bridge (a few µs per group frame taken from the master). Measured with spoof_d alone,
// 50 shots, --auth off: SCHED_OTHER or FIFO 50/75 on CPU 1, 0-1 of the spoofed D frames came
// before the master's; FIFO 75 on CPU 0, above the module host there, 50 of 50, but that CPU is
// the spinning host's, and its real-time time then nears the kernel's 95 % limit (one run held
// on a 50 ms stall); FIFO 85 on CPU 1, every one. The listening rogue of the first run needs no
// haste and stays SCHED_OTHER: on this loaded 2-CPU VM the first run is the baseline.
const std::string kRogueScheduling = " --priority 85 --cpu 1";

std::string rogue_record_args(const std::string& pcap) {
    // Listens from the first A request to the end of the run (vdc-hil stops it), sends nothing.
    return "--attack none --start-after 0 --duration 60 --record " + pcap;
}

std::string rogue_attack_args(const std::string& pcap) {
    // 0.5 s of recording (replay_d's frames), then 2 s of every attack, 25 shots a second each.
    return "--attack all --replay " + pcap + " --start-after 0.5 --duration 2 --rate 25 --seed 7 --torque " +
           std::to_string(kForgedTorque) + " --position " + std::to_string(kForgedPosition) + " --target-module 2" +
           kRogueScheduling;
}

std::uint64_t sent(const json& rogue, const char* attack, const char* field = "sent") {
    return rogue["attacks"][attack][field].get<std::uint64_t>();
}
std::uint64_t counter(const json& module, const char* name) { return module["counters"][name].get<std::uint64_t>(); }

// The arm's applied torques (arm.csv, its truth log). A spoofed D carries +90 N·m for every
// module, which each applies as its +11 N·m limit: its mark is a step with every joint at +limit.
// A joint alone at a limit is not one: after a scheduling stall (the arm steps on with the last
// torques, the master misses cycles) the law's own correction can reach the limit (seen: 4 steps
// in one run with every rogue frame refused).
struct ArmTorques {
    std::size_t rows = 0, at_limit = 0, forged = 0;
    double max_abs = 0.0;
};
ArmTorques arm_torques(const std::string& logs) {
    const auto t = vdc::hil::CsvTable::read(logs + "/arm.csv");
    ArmTorques a;
    a.rows = t.rows();
    for (std::size_t r = 0; r < t.rows(); ++r) {
        bool all_plus = true;
        for (int k = 1; k <= kModules; ++k) {
            const double v = t.at(r, t.column("tau" + std::to_string(k)));
            a.max_abs = std::max(a.max_abs, std::abs(v));
            if (std::abs(v) >= kTorqueLimit - 1e-9) ++a.at_limit;
            all_plus = all_plus && v >= kTorqueLimit - 1e-9;
        }
        if (all_plus) ++a.forged;
    }
    return a;
}

// Cycles of the master's log whose q_2 is the forged position (the master took the forged reply).
std::size_t forged_positions_used(const std::string& logs) {
    const auto t = vdc::hil::CsvTable::read(logs + "/master.csv");
    const std::size_t c = t.column("q_2");
    std::size_t n = 0;
    for (std::size_t r = 0; r < t.rows(); ++r)
        if (std::abs(t.at(r, c) - kForgedPosition) < 1e-4) ++n;
    return n;
}

void print_counters(const char* what, const HilRun& r) {
    std::cout << what << ": exit " << r.status.text() << ", tracking_rms_rad " << r.report["tracking_rms_rad"]
              << ", max " << r.report["tracking_max_rad"] << ", held_cycles " << r.report["held_cycles"]
              << ", stopped_reason " << r.report["stopped_reason"] << "\n  rogue: " << r.report["rogue"]["attacks"].dump()
              << "\n  master_side: " << r.report["master_side"].dump() << "\n";
    for (const json& m : r.report["module_diagnostics"]) {
        const json& c = m["counters"];
        std::cout << "  " << m["module"].get<std::string>() << ": state " << m["state"] << " faults " << m["faults"];
        for (const char* k : {"crc_errors", "decode_errors", "auth_no_tag", "auth_wrong_key", "auth_bad_tag",
                              "auth_no_session", "auth_unconfirmed", "stale_cycle", "wrong_session", "foreign_source",
                              "cycle_not_newer", "cycle_beyond_window", "torque_clamped", "torque_commands",
                              "d_without_b", "watchdog_trips", "limit_trips"})
            std::cout << " " << k << "=" << c[k];
        std::cout << "\n";
    }
}

// The first run: the rogue records the master's frames and sends nothing.
HilRun record_run(const std::string& dir, const std::string& auth, const std::string& pcap) {
    HilRun r = run_hil(dir, {"--auth", auth, "--rogue", rogue_record_args(pcap)});
    EXPECT_TRUE(r.status.ok()) << r.status.text() << "\n" << r.output;
    EXPECT_TRUE(r.report.is_object()) << r.output;
    const json& rg = r.report["rogue"];
    EXPECT_EQ(rg["exit"].value("exit_code", -1), 0) << rg.dump(2);
    EXPECT_GT(rg["recorded_frames"].get<std::uint64_t>(), 1000u) << rg.dump(2);
    EXPECT_EQ(rg["sent_total"].get<std::uint64_t>(), 0u);
    EXPECT_EQ(rg["learnt"]["master_tagged"].get<bool>(), auth == "required");
    return r;
}

// Every attack ran and put frames on the wire (the forged reply needs module 2's MAC: vdc-hil
// gives it; the replay needs a recorded D).
void expect_every_attack_sent(const json& rg) {
    ASSERT_TRUE(rg.is_object());
    EXPECT_EQ(rg["exit"].value("exit_code", -1), 0) << rg.dump(2);
    EXPECT_GT(rg["replay_frames_loaded"].get<std::uint64_t>(), 1000u);
    EXPECT_GT(rg["captured_d"].get<std::uint64_t>(), 100u);
    for (const char* a : {"garbage", "bad_crc", "spoof_d", "spoof_d_wrong_key", "replay_d", "forge_a",
                          "forge_a_wrong_key", "previous_session"}) {
        // 25 shots a second for 2 s; a spoofed D waits for a B with no other spoofed D pending.
        EXPECT_GE(sent(rg, a), 20u) << a << " " << rg["attacks"].dump();
        EXPECT_EQ(sent(rg, a, "send_errors"), 0u) << a;
        EXPECT_EQ(sent(rg, a, "skipped"), 0u) << a;
    }
}

// What no receiver takes whether or not it has the key: garbage and bad CRCs (refused before
// the tag is looked at), D frames of this run replayed (their cycle is not the open one).
void expect_black_channel_refusals(const HilRun& r) {
    const json& rg = r.report["rogue"];
    for (const json& m : r.report["module_diagnostics"]) {
        EXPECT_GE(counter(m, "crc_errors") + counter(m, "decode_errors"),
                  sent(rg, "garbage", "to_group") + sent(rg, "bad_crc", "to_group"))
            << m["module"];
        EXPECT_GE(counter(m, "crc_errors"), sent(rg, "bad_crc", "to_group")) << m["module"];
        EXPECT_GE(counter(m, "stale_cycle"), sent(rg, "replay_d")) << m["module"];
    }
}

// The two runs of a test: the rogue listening and recording (the baseline, and the "previous
// session"), then every attack, both with `--auth auth`.
std::pair<HilRun, HilRun> baseline_and_attack(const std::string& tag, const std::string& auth) {
    const std::string dir = test_dir(tag);
    const std::string pcap = dir + "-previous.pcap";
    fs::remove(pcap);
    HilRun base = record_run(dir + "-record", auth, pcap);
    HilRun r = run_hil(dir + "-attack", {"--auth", auth, "--rogue", rogue_attack_args(pcap)});
    print_counters("baseline (rogue listening)", base);
    print_counters("attacked", r);
    fs::remove(pcap);
    return {std::move(base), std::move(r)};
}

// --auth required: nothing the rogue sends is used.
TEST_F(Rogue, WithTheBusKeyNothingForgedIsUsedAndTheArmTracks) {
    const auto [base, r] = baseline_and_attack("key", "required");
    ASSERT_TRUE(base.status.ok());
    ASSERT_TRUE(r.report.is_object()) << r.output;
    const json& rg = r.report["rogue"];
    expect_every_attack_sent(rg);

    // The run completes, never held, tracking as in the run without attacks.
    EXPECT_TRUE(r.status.ok()) << r.status.text() << "\n" << r.output;
    EXPECT_TRUE(r.report["failure"].is_null()) << r.report["failure"];
    EXPECT_TRUE(r.report["stopped_reason"].is_null()) << r.report["stopped_reason"];
    EXPECT_EQ(r.report["held_cycles"].get<int>(), 0);
    const double rms = r.report["tracking_rms_rad"].get<double>(), rms0 = base.report["tracking_rms_rad"].get<double>();
    EXPECT_LT(rms, 0.10 * kAmplitude);
    // A VM stall in either run moves the RMS by a few 1e-5 (3.7e-5 to 1.2e-4 rad seen in runs
    // with no frame of the rogue used); a forged torque used moves it by 1e-2 (the test below).
    EXPECT_LE(rms, 3.0 * rms0 + 5e-4) << "baseline " << rms0;

    // The arm never saw a forged torque, nor the master a forged position.
    const ArmTorques arm = arm_torques(r.logs);
    std::cout << "arm rows " << arm.rows << ", joint torques at the limit " << arm.at_limit << ", steps with every "
              << "joint at +limit " << arm.forged << ", max |tau| " << arm.max_abs << "\n";
    EXPECT_GT(arm.rows, 2000u);
    EXPECT_EQ(arm.forged, 0u);
    EXPECT_LE(arm.max_abs, kTorqueLimit);
    EXPECT_EQ(forged_positions_used(r.logs), 0u);

    // Each module refused every frame that reached it, by reason, before using any of it. The
    // tag counters move only for the rogue's frames (every frame of the master and the modules
    // is tagged with the session's keys): equal, not merely at least.
    expect_black_channel_refusals(r);
    for (const json& m : r.report["module_diagnostics"]) {
        EXPECT_EQ(counter(m, "auth_no_tag"), sent(rg, "spoof_d")) << m["module"];
        // A tag under another key, and the first run's frames (their session's group key).
        EXPECT_EQ(counter(m, "auth_bad_tag"), sent(rg, "spoof_d_wrong_key") + sent(rg, "previous_session"))
            << m["module"];
        EXPECT_EQ(counter(m, "crc_errors") + counter(m, "decode_errors"),
                  sent(rg, "garbage", "to_group") + sent(rg, "bad_crc", "to_group"))
            << m["module"];
        EXPECT_EQ(counter(m, "auth_wrong_key") + counter(m, "auth_no_session") + counter(m, "auth_unconfirmed"), 0u);
        EXPECT_EQ(counter(m, "watchdog_trips") + counter(m, "limit_trips"), 0u) << m["module"];
    }
    // The master refused the forged replies (to its MAC) and the rogue's group frames, which it
    // receives too (a replayed D of its own checks: it is not a reply, so it is ignored).
    const json& ms = r.report["master_side"];
    EXPECT_EQ(ms["auth_no_tag"].get<std::uint64_t>(), sent(rg, "forge_a") + sent(rg, "spoof_d"));
    EXPECT_EQ(ms["auth_bad_tag"].get<std::uint64_t>(),
              sent(rg, "forge_a_wrong_key") + sent(rg, "spoof_d_wrong_key") + sent(rg, "previous_session"));
    EXPECT_EQ(ms["rejected_frames"].get<std::uint64_t>(),
              sent(rg, "garbage") + sent(rg, "bad_crc") + sent(rg, "forge_a") + sent(rg, "forge_a_wrong_key") +
                  sent(rg, "spoof_d") + sent(rg, "spoof_d_wrong_key") + sent(rg, "previous_session"));
    EXPECT_EQ(ms["duplicate_replies"].get<std::uint64_t>(), 0u);
    EXPECT_TRUE(r.report["teardown"]["clean"].get<bool>()) << r.report["teardown"].dump();
}

// --auth off: the same attacks. The black channel's rules still refuse garbage, bad CRCs and
// the replayed D (stale cycle), but what comes with the master's or a module's own MAC is
// taken: the forged A reply (q_2 = 1 rad) is the master's q_2 for that cycle, and the master,
// seeing a joint a radian off its path, stops the arm at once on its following-error limit
// (docs/master.md, "Safety"): a safe stop, but one the rogue caused. With the key (above) no
// forged frame is taken and the run ends as the baseline.
TEST_F(Rogue, WithoutTheBusKeyForgedFramesAreTakenAndTheArmStops) {
    const auto [base, r] = baseline_and_attack("nokey", "off");
    ASSERT_TRUE(base.status.ok());
    ASSERT_TRUE(r.report.is_object()) << r.output;
    const json& rg = r.report["rogue"];
    ASSERT_TRUE(rg.is_object());
    EXPECT_EQ(rg["exit"].value("exit_code", -1), 0) << rg.dump(2);
    expect_black_channel_refusals(r);
    for (const json& m : r.report["module_diagnostics"])
        EXPECT_EQ(counter(m, "auth_no_tag") + counter(m, "auth_bad_tag"), 0u) << m["module"];  // no key, no check
    const std::size_t forged_q = forged_positions_used(r.logs);
    const ArmTorques arm = arm_torques(r.logs);
    std::cout << "forged q_2 used in " << forged_q << " master cycles; arm rows " << arm.rows << ", joint torques at "
              << "the limit " << arm.at_limit << ", steps with every joint at +limit " << arm.forged << "\n";
    EXPECT_GE(forged_q, 1u) << "the forged A reply was not taken";
    EXPECT_FALSE(r.status.ok()) << r.output;
    const std::string why = r.report["stopped_reason"].is_string() ? r.report["stopped_reason"].get<std::string>() : "";
    EXPECT_NE(why.find("following error"), std::string::npos) << why;
    EXPECT_NE(why.find("limits.following_error"), std::string::npos) << why;
    // Garbage and bad CRCs are all the master refused: without a key it has no tag to check.
    EXPECT_LE(r.report["master_side"]["rejected_frames"].get<std::uint64_t>(), sent(rg, "garbage") + sent(rg, "bad_crc"));
    EXPECT_TRUE(r.report["teardown"]["clean"].get<bool>()) << r.report["teardown"].dump();
}

}  // namespace
