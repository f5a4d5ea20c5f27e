// vdc-hil's recovery records (tools/vdc_hil/src/recovery.hpp) from a recorded master log and
// master events with known numbers: every time and RMS is worked out by hand in the comments.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <string>

#include "recovery.hpp"

namespace {
using nlohmann::json;
using namespace vdc::hil;

constexpr std::int64_t kT0 = 1'000'000'000'000;  // CLOCK_MONOTONIC of cycle 0
constexpr std::int64_t kPeriodNs = 1'000'000;    // 1 kHz
std::int64_t at_cycle(double c) { return kT0 + static_cast<std::int64_t>(std::llround(c * kPeriodNs)); }

// Two joints, q = 0, q_des = e on both, so a row's Σ e² is 2 e² and a block of rows with error
// e has RMS e. Cycles 1..3000:
//   1..1000     e = 0.01   (before the kill, at cycle 1000.4)
//   1001..1051  e = 0.03   (module lost, its value held: neither before nor after)
//   1052..2199  e = 0, held = 1
//   2200..2299  e = 0.05   (resumed at 2200)
//   2300..3000  e = 0.015
std::string write_log(bool with_held_column) {
    const std::string path = "/tmp/vdc_recovery_test_" + std::to_string(::getpid()) + ".csv";
    std::FILE* f = std::fopen(path.c_str(), "w");
    std::fprintf(f, "cycle,t_s,q_1,q_2,q_des_1,q_des_2,tau_1,tau_2,comm_us%s\n", with_held_column ? ",held" : "");
    for (int c = 1; c <= 3000; ++c) {
        const double e = c <= 1000 ? 0.01 : c <= 1051 ? 0.03 : c < 2200 ? 0.0 : c < 2300 ? 0.05 : 0.015;
        const int held = c > 1051 && c < 2200;
        std::fprintf(f, "%d,%.6f,0,0,%.17g,%.17g,1,2,200", c, c * 1e-3, e, e);
        if (with_held_column) std::fprintf(f, ",%d", held);
        std::fprintf(f, "\n");
    }
    std::fclose(f);
    return path;
}

json event(const char* name, double cycle, json address, json extra = json::object()) {
    json e{{"event", name},
           {"t_ns", at_cycle(cycle)},
           {"cycle", static_cast<std::int64_t>(cycle)},
           {"module", address.is_null() ? json(nullptr) : json("m" + std::to_string(address.get<int>()))},
           {"address", address},
           {"reason", "test"}};
    for (auto& [k, v] : extra.items()) e[k] = v;
    return e;
}

SwapObservation swap_of_module_2() {
    SwapObservation w;
    w.module = 2;
    w.module_name = "m2";
    w.serial_before = "m2";
    w.enabled_ns = kT0;
    w.killed_ns = at_cycle(1000.4);
    w.spare_started_ns = at_cycle(2000);
    w.braked_ns = at_cycle(1053);
    w.period_s = 1e-3;
    return w;
}

TEST(HilRecovery, SwapRecordFromLogAndEvents) {
    const std::string csv = write_log(true);
    const TrackingLog log = read_tracking_log(csv);
    ASSERT_EQ(log.rows(), 3000u);
    EXPECT_EQ(log.joints, 2u);
    const json report{{"events",
                       {event("hold", 500, 1),  // before the kill: another story, not copied
                        event("hold", 1051, 2),
                        event("replacement_accepted", 2100, 2, {{"serial_before", "m2"}, {"serial_after", "m2-r1"}}),
                        event("resumed", 2200, nullptr)}}};
    const auto events = master_events(report);
    ASSERT_EQ(events.size(), 4u);
    const json r = recovery_record(swap_of_module_2(), events, &log);

    EXPECT_EQ(r["module"], 2);
    EXPECT_NEAR(r["killed_at_s"].get<double>(), 1.0004, 1e-12);
    EXPECT_NEAR(r["spare_started_at_s"].get<double>(), 2.0, 1e-12);
    EXPECT_NEAR(r["time_to_hold_s"].get<double>(), 0.0506, 1e-12);     // 1051 − 1000.4 cycles
    EXPECT_NEAR(r["time_to_brake_s"].get<double>(), 0.0526, 1e-12);    // 1053 − 1000.4
    EXPECT_NEAR(r["time_held_s"].get<double>(), 1.149, 1e-12);         // 2200 − 1051
    EXPECT_NEAR(r["time_to_resume_s"].get<double>(), 1.1996, 1e-12);   // 2200 − 1000.4
    // Before: cycles 1..1000, e = 0.01 on both joints.
    EXPECT_NEAR(r["tracking_rms_before_rad"].get<double>(), 0.01, 1e-15);
    // After: 100 rows of 0.05 and 701 of 0.015.
    EXPECT_NEAR(r["tracking_rms_after_rad"].get<double>(), std::sqrt((100 * 0.0025 + 701 * 0.000225) / 801.0), 1e-15);
    // A 100-row window is within 2 × 0.01 when it holds at most 7 rows of 0.05
    // (7·0.0025 + 93·0.000225 = 0.038425 ≤ 100·0.0004; 8 rows give 0.0407): rows 2293..2392,
    // ending at the start of cycle 2393, 2393 − 1000.4 cycles after the kill.
    EXPECT_NEAR(r["time_to_tracking_s"].get<double>(), 1.3926, 1e-12);
    EXPECT_EQ(r["serial_before"], "m2");
    EXPECT_EQ(r["serial_after"], "m2-r1");
    EXPECT_EQ(r["replacement"], "accepted");
    ASSERT_EQ(r["master_events"].size(), 3u);
    EXPECT_EQ(r["master_events"][0]["event"], "hold");
    EXPECT_EQ(r["master_events"][0]["cycle"], 1051);
    EXPECT_EQ(r["master_events"][2]["event"], "resumed");
    std::remove(csv.c_str());
}

TEST(HilRecovery, RefusedSpareLeavesTheArmHeld) {
    const std::string csv = write_log(true);
    const TrackingLog log = read_tracking_log(csv);
    const json report{{"events",
                       {event("hold", 1051, 2),
                        event("replacement_refused", 2100, 2,
                              {{"field", "tip_frame.p[0]"}, {"expected", 0.2}, {"got", 0.25}})}}};
    const json r = recovery_record(swap_of_module_2(), master_events(report), &log);
    EXPECT_EQ(r["replacement"], "refused");
    EXPECT_NEAR(r["time_to_hold_s"].get<double>(), 0.0506, 1e-12);
    EXPECT_NEAR(r["tracking_rms_before_rad"].get<double>(), 0.01, 1e-15);
    for (const char* k : {"time_held_s", "time_to_resume_s", "time_to_tracking_s", "tracking_rms_after_rad",
                          "serial_after"})
        EXPECT_TRUE(r[k].is_null()) << k << " " << r[k];
    EXPECT_EQ(r["master_events"][1]["field"], "tip_frame.p[0]");
    std::remove(csv.c_str());
}

TEST(HilRecovery, NoEventsNoLogGivesOnlyWhatVdcHilSaw) {
    const json r = recovery_record(swap_of_module_2(), {}, nullptr);
    EXPECT_NEAR(r["killed_at_s"].get<double>(), 1.0004, 1e-12);
    EXPECT_NEAR(r["time_to_brake_s"].get<double>(), 0.0526, 1e-12);
    for (const char* k : {"time_to_hold_s", "time_to_resume_s", "tracking_rms_before_rad", "replacement"})
        EXPECT_TRUE(r[k].is_null()) << k;
    EXPECT_TRUE(r["master_events"].is_array() && r["master_events"].empty());
}

TEST(HilRecovery, TheNextSwapEndsThisOnesEventsAndRows) {
    const std::string csv = write_log(true);
    const TrackingLog log = read_tracking_log(csv);
    SwapObservation w = swap_of_module_2();
    w.until_ns = at_cycle(2300);  // the next swap: its rows and events are not this one's
    const json report{{"events",
                       {event("hold", 1051, 2), event("resumed", 2200, nullptr), event("hold", 2351, 3),
                        event("resumed", 2500, nullptr)}}};
    const json r = recovery_record(w, master_events(report), &log);
    EXPECT_EQ(r["master_events"].size(), 2u);
    EXPECT_NEAR(r["tracking_rms_after_rad"].get<double>(), 0.05, 1e-15);  // rows 2200..2299 only
    EXPECT_TRUE(r["time_to_tracking_s"].is_null());                       // no good window before 2300
    std::remove(csv.c_str());
}

TEST(HilRecovery, LogWithoutHeldColumnCountsEveryRow) {
    const std::string csv = write_log(false);
    const TrackingLog log = read_tracking_log(csv);
    for (auto h : log.held) ASSERT_EQ(h, 0);
    // Rows 1..1000 at 0.01 and 1001..1051 at 0.03.
    EXPECT_NEAR(*tracking_rms(log, 0, 1051), std::sqrt((1000 * 1e-4 + 51 * 9e-4) / 1051.0), 1e-15);
    EXPECT_FALSE(tracking_rms(log, 5, 5).has_value());
    std::remove(csv.c_str());
}

TEST(HilRecovery, MalformedEventsAreSkipped) {
    const json report{{"events", {json{{"event", "hold"}}, json{{"event", "hold"}, {"t_ns", 1.5}, {"cycle", 3}},
                                  event("resumed", 10, nullptr)}}};
    const auto e = master_events(report);
    ASSERT_EQ(e.size(), 1u);
    EXPECT_EQ(e[0].event, "resumed");
    EXPECT_FALSE(e[0].address.has_value());
    EXPECT_TRUE(master_events(json{{"cycles", 3}}).empty());
}

TEST(HilRecovery, RestartRecord) {
    RestartObservation o;
    o.enabled_ns = kT0;
    o.killed_ns = at_cycle(2000.5);
    o.new_master_started_ns = at_cycle(2003);
    o.running_ns = at_cycle(2750.5);
    o.first_master_pid = 100;
    o.first_master_exit = json{{"signal", 9}};
    o.new_master_pid = 200;
    o.daemon_pids = {42};
    const json r = master_restart_record(o);
    EXPECT_NEAR(r["killed_at_s"].get<double>(), 2.0005, 1e-12);
    EXPECT_NEAR(r["new_master_started_at_s"].get<double>(), 2.003, 1e-12);
    EXPECT_NEAR(r["time_to_running_s"].get<double>(), 0.75, 1e-12);
    EXPECT_EQ(r["first_master_exit"]["signal"], 9);
    EXPECT_EQ(r["daemon_pids_at_kill"], json::array({42}));
}

}  // namespace
