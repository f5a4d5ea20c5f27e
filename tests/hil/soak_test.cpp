// The soak figures (tools/vdc_hil/src/soak.hpp). Unit: the trend, the master-log reader and the
// bounds on known numbers. HIL: 6 modules for 20 s at the programs' shipped defaults with
// --soak-check, every real-time loop at zero heap allocations (needs root: fails without it).
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <fstream>
#include <string>

#include "hil_run.hpp"
#include "soak.hpp"

using nlohmann::json;

namespace {

json passing_soak() {
    json p{{"role", "master"},
           {"name", "vdc-master"},
           {"pid", 1},
           {"rss_kib", {{"start", 5000}, {"end", 5004}, {"max", 5008}, {"growth", 4}, {"max_growth", 8}}},
           {"rt_allocations", 0},
           {"rt_first_allocation", nullptr}};
    return json{{"started", true},
                {"processes", json::array({p})},
                {"lost_replies", {{"trend_rise_per_minute", 0.0}, {"mean_per_minute", 2.0}}}};
}

}  // namespace

TEST(SoakTrend, TheilSenIsTheMedianPairSlopeAndIgnoresABurst) {
    // y = 2 t + 1 exactly, then one burst at t = 3: the median pair slope stays 2.
    const std::vector<double> t{0, 1, 2, 3, 4, 5, 6};
    std::vector<double> y{1, 3, 5, 7, 9, 11, 13};
    EXPECT_DOUBLE_EQ(vdc::hil::theil_sen_slope(t, y), 2.0);
    y[3] = 500;
    EXPECT_DOUBLE_EQ(vdc::hil::theil_sen_slope(t, y), 2.0);
    EXPECT_DOUBLE_EQ(vdc::hil::theil_sen_slope(std::vector<double>{1.0}, std::vector<double>{4.0}), 0.0);
}

TEST(SoakMasterLog, ReadsCompleteLinesAsTheFileGrows) {
    const std::string path = testing::TempDir() + "/soak-master-" + std::to_string(::getpid()) + ".csv";
    {
        std::ofstream f(path);
        f << "cycle,t_s,comm_us,lost_replies,held\n0,0.001,100,0,0\n1,0.002,100,2,0\n2,0.0";  // a partial line
    }
    vdc::hil::MasterLogTail tail(path);
    tail.poll();
    EXPECT_EQ(tail.cycles(), 2u);
    EXPECT_EQ(tail.lost(), 2u);
    {
        std::ofstream f(path, std::ios::app);
        f << "03,100,3,0\n";
    }
    tail.poll();
    EXPECT_EQ(tail.cycles(), 3u);
    EXPECT_EQ(tail.lost(), 5u);
    std::remove(path.c_str());
}

TEST(SoakMemory, ReadsThisProcesssRss) {
    const auto m = vdc::hil::read_proc_memory(::getpid());
    ASSERT_TRUE(m.has_value());
    EXPECT_GT(m->rss_kib, 0);
    EXPECT_GE(m->hwm_kib, m->rss_kib);
}

TEST(SoakBounds, EachBoundCanFail) {
    EXPECT_TRUE(vdc::hil::soak_failures(passing_soak()).empty());
    json a = passing_soak();
    a["processes"][0]["rt_allocations"] = 1;
    ASSERT_EQ(vdc::hil::soak_failures(a).size(), 1u);
    EXPECT_NE(vdc::hil::soak_failures(a)[0].find("1 heap allocations"), std::string::npos);
    json unknown = passing_soak();
    unknown["processes"][0]["rt_allocations"] = nullptr;
    EXPECT_EQ(vdc::hil::soak_failures(unknown).size(), 1u);
    json g = passing_soak();
    g["processes"][0]["rss_kib"]["growth"] = 1025;  // 1 KiB past the 1 MiB bound
    ASSERT_EQ(vdc::hil::soak_failures(g).size(), 1u);
    EXPECT_NE(vdc::hil::soak_failures(g)[0].find("grew by 1025 KiB"), std::string::npos);
    json l = passing_soak();
    l["lost_replies"]["trend_rise_per_minute"] = 6.5;  // bound max(6, 0.5 × 2)
    EXPECT_EQ(vdc::hil::soak_failures(l).size(), 1u);
    l["lost_replies"]["mean_per_minute"] = 20.0;  // bound now 10
    EXPECT_TRUE(vdc::hil::soak_failures(l).empty());
}

TEST(SoakRun, SixModulesTwentySecondsNoRealTimeLoopAllocates) {
    ASSERT_EQ(::geteuid(), 0u) << "the HIL needs root (network namespaces)";
    const vdc::test::HilRun r = vdc::test::run_vdc_hil(VDC_HIL_BIN, testing::TempDir() + "/soak-run", "vdcsoak0",
                                                       {"--modules", "6", "--duration", "20", "--soak-check"});
    ASSERT_TRUE(r.report.is_object()) << r.output;
    const json& soak = r.report["soak"];
    ASSERT_TRUE(soak.is_object()) << r.output;
    EXPECT_DOUBLE_EQ(soak["sample_every_s"].get<double>(), 1.0);  // the default below 10 minutes
    // The arm, the one module host, the master.
    ASSERT_EQ(soak["processes"].size(), 3u) << soak.dump(2);
    for (const json& p : soak["processes"]) {
        SCOPED_TRACE(p["role"].get<std::string>());
        ASSERT_TRUE(p["rt_allocations"].is_number()) << p.dump();
        EXPECT_EQ(p["rt_allocations"].get<std::uint64_t>(), 0u) << p["rt_first_allocation"].dump();
        const json& rss = p["rss_kib"];
        ASSERT_TRUE(rss.is_object()) << p.dump();
        EXPECT_GT(rss["start"].get<std::int64_t>(), 1000);  // a C++ program with its libraries: > 1 MiB
        EXPECT_GE(rss["max"].get<std::int64_t>(), rss["start"].get<std::int64_t>());
        EXPECT_GE(rss["max"].get<std::int64_t>(), rss["end"].get<std::int64_t>());
        EXPECT_GE(p["hwm_kib"]["end"].get<std::int64_t>(), rss["max"].get<std::int64_t>());
        // A sample a second for 20 s (the master's series stops when it exits).
        EXPECT_GE(p["rss_samples"]["kib"].size(), 18u);
        // The end is read within the last second of the run.
        EXPECT_GT(p["end_at_s"].get<double>(), 19.0);
    }
    const json& loss = soak["lost_replies"];
    ASSERT_TRUE(loss.is_object());
    EXPECT_FALSE(loss.contains("error")) << loss.dump();
    // Every cycle of the master's log is read: the master's own count, 20 s at 1 kHz.
    EXPECT_EQ(loss["cycles"], r.report["cycles"]);
    EXPECT_GT(loss["cycles"].get<double>(), 19000.0);
    EXPECT_EQ(loss["total"], r.report["lost_replies"]["total"]);
    // One rate per 1 s interval: 19 or 20 of them, times increasing.
    ASSERT_GE(loss["per_minute"].size(), 18u);
    ASSERT_EQ(loss["per_minute"].size(), loss["t_min"].size());
    for (std::size_t i = 1; i < loss["t_min"].size(); ++i)
        EXPECT_GT(loss["t_min"][i].get<double>(), loss["t_min"][i - 1].get<double>());
    EXPECT_TRUE(loss["slope_per_minute_per_minute"].is_number());
    EXPECT_TRUE(soak["failures"].empty()) << soak["failures"].dump(2);
    EXPECT_EQ(r.status.code, 0) << r.output;
}
