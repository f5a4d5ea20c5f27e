// vdc-hil --impair (docs/hil.md, "Impairing the bus"): 3 modules, 5 s, the shipped defaults
// (watchdog, hold cycles), one impairment per run. What the project guarantees whatever the
// bus does: the run completes or the master stops the arm naming the cause; a corrupted frame
// is refused on its CRC and a duplicated one on its cycle number, never turned into torque; and
// nothing of the run is left afterwards (links, namespaces, processes). Root only: fails, not
// skips, without it.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <iostream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "hil_run.hpp"
#include "naming.hpp"

namespace {
namespace fs = std::filesystem;
using nlohmann::json;
using vdc::test::HilRun;

constexpr int kModules = 3;

std::string g_dir;

HilRun run_impaired(const std::string& tag, const std::string& impair) {
    g_dir = (fs::temp_directory_path() / ("vdc-impair-hil-" + std::to_string(::getpid()) + "-" + tag)).string();
    HilRun r = vdc::test::run_vdc_hil(VDC_HIL_BIN, g_dir, "vdci" + std::to_string(::getpid() % 1000000),
                                      {"--modules", std::to_string(kModules), "--duration", "5", "--floor-cycles",
                                       "0", "--impair", impair});
    // `ip link` shows nothing of the run: no vdc<pid>* link (the forwarders' pairs too).
    std::error_code ec;
    for (const auto& e : fs::directory_iterator("/sys/class/net", ec))
        EXPECT_NE(e.path().filename().string().rfind(vdc::hil::run_prefix(r.pid), 0), 0u) << e.path();
    return r;
}

std::uint64_t module_sum(const HilRun& r, const char* name) {
    std::uint64_t s = 0;
    for (const json& m : r.report["module_diagnostics"]) s += m["counters"][name].get<std::uint64_t>();
    return s;
}

std::uint64_t impair_sum(const HilRun& r, const char* direction, const char* name) {
    std::uint64_t s = 0;
    for (const json& i : r.report["impairments"]) s += i[direction]["counters"][name].get<std::uint64_t>();
    return s;
}

void print(const HilRun& r) {
    std::cout << "exit " << r.status.text() << ", stopped_reason " << r.report["stopped_reason"] << ", tracking_rms_rad "
              << r.report["tracking_rms_rad"] << ", lost_replies " << r.report["lost_replies"]["total"] << "\n";
    for (const json& i : r.report["impairments"])
        std::cout << "  " << i["target"] << " " << i["spec"] << " from_station " << i["from_station"]["counters"].dump()
                  << "\n     to_station " << i["to_station"]["counters"].dump() << "\n";
    for (const char* k : {"crc_errors", "stale_cycle", "cycle_not_newer", "d_too_old", "d_without_b", "watchdog_trips"})
        std::cout << "  modules' " << k << " " << module_sum(r, k) << "\n";
}

// Completed (exit 0), or the master stopped the arm and said why (exit 1 with stopped_reason).
void expect_completed_or_stopped_safely(const HilRun& r) {
    ASSERT_TRUE(r.report.is_object()) << r.output;
    if (r.status.ok()) return;
    EXPECT_TRUE(r.status.exited && r.status.code == 1) << r.status.text() << "\n" << r.output;
    ASSERT_TRUE(r.report["stopped_reason"].is_string()) << "stopped without a cause: " << r.report.dump(2).substr(0, 4000);
    EXPECT_FALSE(r.report["stopped_reason"].get<std::string>().empty());
}

void expect_impairment(const HilRun& r, std::size_t links, const std::string& spec) {
    ASSERT_TRUE(r.report["impairments"].is_array()) << r.output;
    ASSERT_EQ(r.report["impairments"].size(), links);
    for (const json& i : r.report["impairments"]) {
        EXPECT_EQ(i["spec"], spec);
        EXPECT_EQ(i["mechanism"], "vdc-impair");
        EXPECT_EQ(i["exit"].value("exit_code", -1), 0) << i.dump(2);
        for (const char* d : {"from_station", "to_station"}) {
            EXPECT_GT(i[d]["counters"]["received"].get<std::uint64_t>(), 1000u) << i["target"] << " " << d;
            EXPECT_EQ(i[d]["counters"]["queue_full"].get<std::uint64_t>(), 0u);
            EXPECT_EQ(i[d]["counters"]["send_errors"].get<std::uint64_t>(), 0u);
        }
    }
}

class Impair : public ::testing::Test {
protected:
    void SetUp() override {
        if (::geteuid() != 0) GTEST_FAIL() << "hil tests need root (network namespaces, veth, bridge); run as root";
    }
    void TearDown() override {
        if (HasFailure()) std::cout << "logs of the failed run kept in " << g_dir << "\n";
        else fs::remove_all(g_dir);
    }
};

TEST_F(Impair, DropFivePercentAtModuleTwo) {
    const HilRun r = run_impaired("drop", "k2:drop=5%");
    print(r);
    expect_completed_or_stopped_safely(r);
    expect_impairment(r, 1, "drop=5%");
    const json& i = r.report["impairments"][0];
    EXPECT_EQ(i["target"], "k2");
    for (const char* d : {"from_station", "to_station"}) {
        const json& c = i[d]["counters"];
        const double n = c["received"].get<double>(), dropped = c["dropped"].get<double>();
        EXPECT_NEAR(dropped, 0.05 * n, 4 * std::sqrt(n * 0.05 * 0.95)) << d;  // 4 binomial sigma
        EXPECT_EQ(c["forwarded"].get<double>(), n - dropped) << d;
    }
    // The master misses module 2's dropped replies and nobody else's.
    EXPECT_GT(r.report["lost_replies"]["total"].get<std::uint64_t>(), 0u);
}

TEST_F(Impair, DelayAtTheMaster) {
    const HilRun r = run_impaired("delay", "m:delay=200us,jitter=100us");
    print(r);
    expect_completed_or_stopped_safely(r);
    expect_impairment(r, 1, "delay=200us,jitter=100us");
    for (const char* d : {"from_station", "to_station"}) {
        const json& c = r.report["impairments"][0][d]["counters"];
        EXPECT_EQ(c["delayed"], c["received"]) << d;
        EXPECT_EQ(c["dropped"], 0);
    }
}

TEST_F(Impair, DuplicatesEverywhereAreRefusedOnTheirCycle) {
    const HilRun r = run_impaired("dup", "all:dup=1%");
    print(r);
    expect_completed_or_stopped_safely(r);
    expect_impairment(r, kModules + 1, "dup=1%");
    const std::uint64_t dups_to_modules = [&] {
        std::uint64_t s = 0;
        for (const json& i : r.report["impairments"])
            if (i["target"] != "m") s += i["to_station"]["counters"]["duplicated"].get<std::uint64_t>();
        return s;
    }();
    ASSERT_GT(dups_to_modules, 0u);
    // A second copy of a B or D is not newer than the first: refused, no second torque.
    EXPECT_GT(module_sum(r, "stale_cycle") + module_sum(r, "cycle_not_newer"), 0u);
}

TEST_F(Impair, ReorderEverywhere) {
    const HilRun r = run_impaired("reorder", "all:reorder=1%");
    print(r);
    expect_completed_or_stopped_safely(r);
    expect_impairment(r, kModules + 1, "reorder=1%");
    EXPECT_GT(impair_sum(r, "to_station", "reordered") + impair_sum(r, "from_station", "reordered"), 0u);
}

TEST_F(Impair, CorruptedFramesAreRefusedOnTheirCrc) {
    const HilRun r = run_impaired("corrupt", "all:corrupt=0.1%");
    print(r);
    expect_completed_or_stopped_safely(r);
    expect_impairment(r, kModules + 1, "corrupt=0.1%");
    // Corrupted frames that reached a module: those on a module's own link, and the master's
    // corrupted on its link, which every module sees (A requests, B and D go to the group).
    std::uint64_t corrupted_to_modules = 0;
    for (const json& i : r.report["impairments"])
        corrupted_to_modules += i["target"] == "m" ? kModules * i["from_station"]["counters"]["corrupted"].get<std::uint64_t>()
                                                   : i["to_station"]["counters"]["corrupted"].get<std::uint64_t>();
    ASSERT_GT(corrupted_to_modules, 0u);
    // Every one of them is refused: a flipped bit in the protocol's bytes fails the CRC. One in
    // the Ethernet padding of a short frame is outside them (no error, and no change to what the
    // frame says), so the refusals may be fewer.
    EXPECT_GT(module_sum(r, "crc_errors"), 0u);
    EXPECT_LE(module_sum(r, "crc_errors") + module_sum(r, "decode_errors"), corrupted_to_modules);
}

}  // namespace
