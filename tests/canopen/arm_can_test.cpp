// The arm with every joint behind a simulated CiA 402 drive (label can): vdc-hil --drives
// cia402, i.e. per module a vcan bus and a vdc-drive-sim on the virtual arm's joint, the module
// host on cia402:IFACE:5. Run by tools/uml/run-can-tests.sh: natively where the kernel has vcan,
// else in User-Mode Linux (this machine), where it fails, never skips, if the guest fails.
//
// On the lockstep arm, one module at 100 Hz, three at 25 Hz. A UML guest has one slow CPU
// (every system call goes through the host: ~40 us each, the clock included), so a module's
// phase A takes ~1 ms there and 200 Hz loses replies; lockstep makes the arm wait for each
// torque, so what is checked is the drive path, not the guest's speed. Its stalls (the whole
// guest stops for 0.1-0.5 s now and then) are left out as in the HIL swap test: held cycles,
// and those within 10 periods of a lost reply.
#include <gtest/gtest.h>
#include <sys/mount.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <algorithm>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "uml_hil.hpp"

using namespace vdc::test;

namespace {

const std::string kSource = VDCBUS_SOURCE_DIR;
constexpr const char* kRate = "100";  // the one-module test's

// How many of `rows` have an arm step k = row + L with |arm[k] - master[row]| <= tol. Master
// cycles and arm steps are one to one in lockstep, but the arm stepped before the first cycle
// and steps on its command timeout when a torque is late, and a stall of the guest can shift
// them by several steps at once. So L is fitted (the lag within ±kSearch of the last that
// matches most of the next kFit rows) at the start of every run of consecutive cycles and after
// two misses in a row, and followed in between: each row may match at L - 2..L + 2, and where
// it does, L moves there. A wrong sign or scale matches at no lag (the torque changes by far
// less between cycles than it would be off). Also returns the lags seen.
std::pair<std::size_t, std::set<long>> matches(const std::vector<double>& master, const std::vector<double>& arm,
                                               const std::vector<std::size_t>& rows, double tol) {
    constexpr long kSearch = 40;
    constexpr std::size_t kFit = 20;
    const auto hit = [&](std::size_t row, long lag) {
        const long k = static_cast<long>(row) + lag;
        return k >= 0 && k < static_cast<long>(arm.size()) && std::abs(arm[k] - master[row]) <= tol;
    };
    // The best lag for rows[from..end) (at most kFit of them) in [lo, hi]; ties go to the nearest to `near`.
    const auto fit = [&](std::size_t from, std::size_t end, long lo, long hi, long near) {
        std::pair<long, std::size_t> best{near, 0};
        for (long l = lo; l <= hi; ++l) {
            std::size_t n = 0;
            for (std::size_t j = from; j < std::min(end, from + kFit); ++j) n += hit(rows[j], l);
            if (n > best.second || (n == best.second && n > 0 && std::abs(l - near) < std::abs(best.first - near)))
                best = {l, n};
        }
        return best.first;
    };
    // The first fit may find any lag (the arm's head start is unknown); later ones look near the last.
    long lag = fit(0, rows.size(), -static_cast<long>(master.size()), static_cast<long>(arm.size()), 0);
    std::size_t total = 0, misses = 0;
    std::set<long> lags;
    for (std::size_t begin = 0; begin < rows.size();) {
        std::size_t end = begin + 1;
        while (end < rows.size() && rows[end] == rows[end - 1] + 1) ++end;
        for (std::size_t j = begin; j < end; ++j) {
            if (j == begin || misses >= 2) {
                lag = fit(j, end, lag - kSearch, lag + kSearch, lag);
                misses = 0;
            }
            bool matched = false;
            for (long d : {0L, -1L, 1L, -2L, 2L})
                if (hit(rows[j], lag + d)) {
                    lag += d;
                    matched = true;
                    break;
                }
            if (matched) {
                ++total;
                lags.insert(lag);
            }
            misses = matched ? 0 : misses + 1;
        }
        begin = end;
    }
    return {total, lags};
}

std::string text(const std::set<long>& s) {
    std::string t;
    for (long v : s) t += (t.empty() ? "" : ",") + std::to_string(v);
    return t;
}

}  // namespace

// One module, its drive scaled as tests/canopen/geared1.yaml says (direction -1, gear 50, 4096
// increments, offset 0.1 rad, rated torque 0.05 N·m): the master's computed torque (ctc: the
// module passes it on) reaches the arm through 0x6071 with its sign and at its scale, each SYNC,
// and the positions come back through 0x6064 in radians to the encoder's resolution.
TEST(ArmCan, OneModuleTorqueAndPositionThroughTheDrive) {
    ensure_dev_shm();
    load_uml_net_modules();
    const HilRun r = run_hil("m1", {"--robot", kSource + "/tests/canopen/geared1.yaml", "--drives", "cia402",
                                    "--controller", "ctc", "--duration", "4"},
                               kRate);
    ASSERT_TRUE(clean_exit(r)) << describe(r);
    const json& d = r.report["drive_sims"][0];
    ASSERT_TRUE(d["sim"].is_object()) << d.dump();
    const double tau_step = d["scaling"]["torque_step_nm"].get<double>();   // rated × gear × 1e-3
    const double q_step = d["scaling"]["position_step_rad"].get<double>();  // 2π / (counts × gear)
    EXPECT_EQ(d["scaling"]["direction"].get<int>(), -1);
    EXPECT_DOUBLE_EQ(tau_step, 0.05 * 50 * 1e-3);
    const json& c = d["sim"]["counters"];
    const long cycles = r.report["cycles"].get<long>();
    // The driver is the SYNC producer: one SYNC per period from the module's configuration on
    // (on its own schedule, not per frame), and an RPDO1 with every torque (held cycles have
    // none), plus configuration's and the stop's.
    const long held = r.report["held_cycles"].get<long>();
    EXPECT_GE(c["syncs"].get<long>(), cycles) << c.dump();
    EXPECT_LE(c["syncs"].get<long>(), std::lround(d["sim"]["wall_time_s"].get<double>() * std::stod(kRate)) + 10)
        << c.dump();
    EXPECT_GE(c["rpdos"].get<long>(), cycles - held) << c.dump();
    EXPECT_EQ(c["faults"].get<long>(), 0) << c.dump();
    EXPECT_EQ(c["torque_clipped"].get<long>(), 0) << c.dump();
    EXPECT_EQ(c["send_errors"].get<long>(), 0) << c.dump();
    EXPECT_EQ(c["sensor_errors"].get<long>(), 0) << c.dump();

    // Every torque the arm applied is a whole number of per-mille steps at the joint, and it
    // varied: it all went through 0x6071.
    const CsvTable arm = CsvTable::read(r.logs + "/arm.csv");
    const CsvTable log = CsvTable::read(r.logs + "/master.csv");
    std::vector<double> arm_tau, arm_q, m_tau, m_q;
    for (std::size_t i = 0; i < arm.rows(); ++i) {
        arm_tau.push_back(arm.at(i, arm.column("tau1")));
        arm_q.push_back(arm.at(i, arm.column("q1")));
    }
    for (std::size_t i = 0; i < log.rows(); ++i) {
        m_tau.push_back(log.at(i, log.column("tau_1")));
        m_q.push_back(log.at(i, log.column("q_1")));
    }
    std::set<long> steps;
    for (std::size_t i = 0; i < arm_tau.size(); ++i) {
        const double n = arm_tau[i] / tau_step;
        ASSERT_NEAR(n, std::round(n), 1e-6) << "tau " << arm_tau[i] << " at step " << i;
        steps.insert(std::lround(n));
    }
    EXPECT_GE(steps.size(), 20u) << "the applied torque hardly changed";

    // Cycle by cycle: the master's torque τ_c went out in D (compact16: one quantum of the
    // torque scale, 100 N·m / 32767), the module turned it into round(τ / step) per mille, the
    // drive applied that × step × direction. So |arm − master| <= (quantum + step) / 2, and a
    // wrong sign or scale would miss by far more. Likewise the position: the drive's increment
    // (rounded: step / 2) sent in A (compact16: 4π / 2^24 rad).
    const std::vector<std::size_t> rows = stall_free_rows(log, 10);
    ASSERT_GT(rows.size(), 200u) << "too few stall-free cycles (" << rows.size() << ") of " << log.rows();
    const double tau_tol = (100.0 / 32767 + tau_step) / 2 + 1e-9;
    const double q_tol = q_step / 2 + 4 * M_PI / (1 << 24) + 1e-9;
    const auto [tau_hits, tau_lags] = matches(m_tau, arm_tau, rows, tau_tol);
    const auto [q_hits, q_lags] = matches(m_q, arm_q, rows, q_tol);
    std::printf("[ figures  ] 1 module, %ld cycles, %zu stall-free: torque within %.3g N·m on %zu (lags %s), position "
                "within %.3g rad on %zu (lags %s); %zu distinct torque steps of %.4g N·m; tracking RMS %.3g rad\n",
                cycles, rows.size(), tau_tol, tau_hits, text(tau_lags).c_str(), q_tol, q_hits, text(q_lags).c_str(),
                steps.size(), tau_step, tracking_rms(log, rows, 1));
    // At least 97 %: the arm steps once per torque, and a cycle whose torque did not reach the
    // drive (the arm then steps on its command timeout) moves the lag; the row where it moves
    // can be ambiguous. Measured: 1-5 rows of 300-400 missed, a wrong sign or scale misses
    // nearly all.
    EXPECT_GE(tau_hits, rows.size() * 97 / 100) << "lags " << text(tau_lags);
    EXPECT_GE(q_hits, rows.size() * 97 / 100) << "lags " << text(q_lags);
    // And the drive's last applied torque is its last 0x6071 at that scale and sign.
    EXPECT_NEAR(d["sim"]["applied_torque_nm"].get<double>(),
                -tau_step * d["sim"]["target_torque_per_mille"].get<double>(), 1e-9);
}

// Three modules on the standard trajectory, tests/canopen/geared3.yaml (a different scaling per
// drive), once with `sim:` joints and once with every joint behind a simulated CiA 402 drive:
// the drive path's tracking within 3x the direct path's. In lockstep the arm's state is the same
// at the SYNC as at A, so what the drives add is their quantisation (an increment, 4.8e-7 to
// 3.1e-5 rad; a per mille, 2.5e-3 to 4e-3 N·m at the joint) and the cycles whose TPDOs came
// after the next A (the drive's sample read twice). 25 Hz: the SYNC goes a quarter period, 10
// ms, before the next A; in this guest a drive waits 2-8 ms for the CPU after a SYNC (three
// drives, the host and the master share its one CPU), so at 50 Hz (a 5 ms lead) 4-22 % of
// the samples were read twice and the ratio was 1.6-4.8; at 25 Hz 1.5-2 % and 1.5-1.6.
TEST(ArmCan, ThreeModulesTrackWithinThreeTimesTheSimJoints) {
    ensure_dev_shm();
    load_uml_net_modules();
    const std::vector<std::string> common = {"--robot", kSource + "/tests/canopen/geared3.yaml", "--duration", "8"};
    auto with = [&](const char* drives) {
        std::vector<std::string> a = common;
        a.insert(a.end(), {"--drives", drives});
        return a;
    };
    const HilRun sim = run_hil("m3-sim", with("sim"), "25");
    ASSERT_TRUE(clean_exit(sim)) << describe(sim);
    const HilRun can = run_hil("m3-cia402", with("cia402"), "25");
    ASSERT_TRUE(clean_exit(can)) << describe(can);

    // 200 cycles each; a run that lost most of them to stalls says nothing about the drives.
    const StallFreeTracking st = stall_free_tracking(sim, 3), ct = stall_free_tracking(can, 3);
    ASSERT_GE(st.rows, 120u) << describe(sim);
    ASSERT_GE(ct.rows, 120u) << describe(can);
    const double sim_rms = st.rms, can_rms = ct.rms;
    std::printf("[ figures  ] 3 modules, 25 Hz: sim joints RMS %.3g rad on %zu stall-free cycles (%.3g on all %zu), "
                "CiA 402 drives RMS %.3g on %zu (%.3g on all %zu): ratio %.2f\n",
                sim_rms, st.rows, sim.report["tracking_rms_rad"].get<double>(), st.cycles, can_rms, ct.rows,
                can.report["tracking_rms_rad"].get<double>(), ct.cycles, can_rms / sim_rms);
    EXPECT_LE(can_rms, 3.0 * sim_rms);
    // And every drive ran clean: no fault, no clipped torque, no failed send, no lost sample.
    for (const json& d : can.report["drive_sims"]) {
        ASSERT_TRUE(d["sim"].is_object()) << d.dump();
        const json& c = d["sim"]["counters"];
        EXPECT_EQ(c["faults"].get<long>(), 0) << c.dump();
        EXPECT_EQ(c["torque_clipped"].get<long>(), 0) << c.dump();
        EXPECT_EQ(c["send_errors"].get<long>(), 0) << c.dump();
        EXPECT_EQ(c["sensor_errors"].get<long>(), 0) << c.dump();
    }
}
