// vdc-hil runs inside a User-Mode Linux guest, for the tests that need vcan (this machine's
// kernel has none): the guest's missing pieces (/dev/shm, the bridge and veth modules), one run
// with its logs kept, and the figures the tests compare (the master's CSV: tracking RMS over
// the cycles a stall of the guest left alone).
#pragma once
#include <gtest/gtest.h>
#include <sys/mount.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "csv_table.hpp"

namespace vdc::test {

using nlohmann::json;
using vdc::hil::CsvTable;

inline const std::string kHil = VDC_HIL;

inline std::string tmp_dir() {
    const char* t = std::getenv("TMPDIR");
    return t && *t ? t : "/tmp";
}

// UML's devtmpfs has no /dev/shm: give it one, so the virtual arm's segment can live there.
inline void ensure_dev_shm() {
    struct stat st {};
    if (::stat("/dev/shm", &st) == 0) return;
    ::mkdir("/dev/shm", 01777);
    ASSERT_EQ(::mount("tmpfs", "/dev/shm", "tmpfs", 0, "mode=1777"), 0) << std::strerror(errno);
}

// run-in-uml.sh --can loads the CAN modules only; vdc-hil's bus needs bridge and veth (and
// IPv6, which it turns off per link): insmod'ed from the UML kernel's modules, in modules.dep
// order, where they are not built in.
inline void load_uml_net_modules() {
    struct stat st {};
    if (::stat("/sys/module/bridge", &st) == 0 && ::stat("/sys/module/veth", &st) == 0) return;
    const std::string m = "/usr/lib/uml/modules/$(uname -r)/kernel/";
    for (const char* k : {"lib/crc-ccitt.ko", "net/ipv6/ipv6.ko", "net/llc/llc.ko", "net/802/stp.ko",
                          "net/bridge/bridge.ko", "drivers/net/veth.ko"})
        (void)std::system(("[ -f " + m + k + " ] && insmod " + m + k + " 2>/dev/null").c_str());
}

struct HilRun {
    int exit_code = -1;
    json report;
    std::string logs, output;
};

// One vdc-hil run with its logs kept. A one-CPU guest gets every process on CPU 0 and a host
// that never spins (a spinning host would starve the drives and the arm).
inline HilRun run_hil(const std::string& tag, const std::vector<std::string>& args, const std::string& rate) {
    HilRun r;
    r.logs = tmp_dir() + "/vdc-uml-hil-" + std::to_string(::getpid()) + "-" + tag;
    const std::string json_path = r.logs + ".json", out_path = r.logs + ".out";
    // The guest's pids repeat from boot to boot: a directory of an earlier boot's run may be there.
    (void)std::system(("rm -rf " + r.logs).c_str());
    std::ostringstream cmd;
    cmd << kHil << " --quiet --floor-cycles 0 --bridge vdcbrcan --keep-logs " << r.logs << " --json " << json_path
        << " --clock lockstep --rate " << rate << " --auto-resume";
    if (::sysconf(_SC_NPROCESSORS_ONLN) < 2) cmd << " --sim-cpu 0 --master-cpu 0 --host-cpu 0 --host-spin-us 0";
    for (const auto& a : args) cmd << " " << a;
    cmd << " > " << out_path << " 2>&1";
    std::printf("[ run      ] %s\n", cmd.str().c_str());
    const int st = std::system(cmd.str().c_str());
    r.exit_code = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
    std::ifstream o(out_path);
    r.output.assign(std::istreambuf_iterator<char>(o), std::istreambuf_iterator<char>());
    std::ifstream j(json_path);
    if (j) r.report = json::parse(j, nullptr, false);
    return r;
}

inline std::string describe(const HilRun& r) {
    const std::string tail = r.output.size() > 3000 ? r.output.substr(r.output.size() - 3000) : r.output;
    return "exit " + std::to_string(r.exit_code) + ", failure: " +
           (r.report.is_object() && r.report.contains("failure") ? r.report["failure"].dump() : "?") + "; logs in " +
           r.logs + "\noutput tail:\n" + tail;
}

inline bool clean_exit(const HilRun& r) {
    return r.report.is_object() && r.exit_code == 0 && r.report["teardown"]["clean"].get<bool>();
}

// Master log rows whose cycle ran (not held) at least `settle` cycles after the last cycle
// that lost a reply: what the control did, not what a stall of the guest did.
inline std::vector<std::size_t> stall_free_rows(const CsvTable& log, std::int64_t settle) {
    const std::size_t c_cycle = log.column("cycle"), c_lost = log.column("lost_replies"), c_held = log.column("held");
    std::vector<std::size_t> rows;
    std::int64_t last_loss = -1'000'000;
    for (std::size_t i = 0; i < log.rows(); ++i) {
        const auto cyc = static_cast<std::int64_t>(log.at(i, c_cycle));
        if (log.at(i, c_lost) > 0) last_loss = cyc;
        if (log.at(i, c_held) == 0 && cyc - last_loss > settle) rows.push_back(i);
    }
    return rows;
}

// RMS over the modules and the given rows of q_k - q_des_k (the master's measured q).
inline double tracking_rms(const CsvTable& log, const std::vector<std::size_t>& rows, int modules) {
    double sum = 0;
    for (std::size_t i : rows)
        for (int k = 1; k <= modules; ++k) {
            const double e = log.at(i, log.column("q_" + std::to_string(k))) -
                             log.at(i, log.column("q_des_" + std::to_string(k)));
            sum += e * e;
        }
    return rows.empty() ? NAN : std::sqrt(sum / (static_cast<double>(rows.size()) * modules));
}

// A run's tracking over its stall-free cycles: the guest stalls now and then for 0.1-0.5 s,
// and the cycles within 10 periods of a lost reply show the stall, not what is tested.
struct StallFreeTracking {
    double rms = NAN;       // rad, over the modules and the rows
    std::size_t rows = 0;   // stall-free cycles
    std::size_t cycles = 0; // all cycles of the log
};
inline StallFreeTracking stall_free_tracking(const HilRun& r, int modules) {
    const CsvTable log = CsvTable::read(r.logs + "/master.csv");
    const std::vector<std::size_t> rows = stall_free_rows(log, 10);
    return {tracking_rms(log, rows, modules), rows.size(), log.rows()};
}

}  // namespace vdc::test
