// The cyclictest reference (tools/vdc_hil/src/cyclictest.hpp).
// CyclictestHistogram.* (label unit): the histogram parser on fixed text, and its percentiles
// against vdc-master's own `percentile` on the same samples.
// CyclictestRun.* (label hil): a real 2 s run at SCHED_FIFO 80 on CPU 1. Needs root and fails
// without it instead of skipping: CI runs as root.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "cyclictest.hpp"
#include "vdcbus/support/percentile.hpp"

using vdc::hil::Cyclictest;
using vdc::hil::CyclictestOptions;
using vdc::hil::CyclictestResult;
using vdc::hil::parse_cyclictest_histogram;

namespace {

// The layout cyclictest 2.x writes with --quiet --histogram=N --histfile=F (one thread).
std::string histogram_text(const std::vector<unsigned>& counts, unsigned max_us, unsigned overflows) {
    std::string s = "# Histogram\n";
    char line[64];
    unsigned total = 0;
    for (std::size_t b = 0; b < counts.size(); ++b) {
        std::snprintf(line, sizeof line, "%06zu %06u\n", b, counts[b]);
        s += line;
        total += counts[b];
    }
    std::snprintf(line, sizeof line, "# Total: %09u\n", total);
    s += line;
    s += "# Min Latencies: 00002\n# Avg Latencies: 00003\n";
    std::snprintf(line, sizeof line, "# Max Latencies: %05u\n# Histogram Overflows: %05u\n", max_us, overflows);
    s += line;
    s += "# Histogram Overflow at cycle number:\n# Thread 0:";
    for (unsigned i = 0; i < overflows; ++i) {
        std::snprintf(line, sizeof line, " %05u", 17 + 100 * i);
        s += line;
    }
    return s + "\n\n";
}

}  // namespace

// A histogram as cyclictest 2.40 writes it (-h 12): 100 samples, one overflow at 7531 µs.
TEST(CyclictestHistogram, ParsesFixedSample) {
    const std::string text =
        "# Histogram\n"
        "000000 000000\n"
        "000001 000000\n"
        "000002 000010\n"
        "000003 000040\n"
        "000004 000030\n"
        "000005 000010\n"
        "000006 000005\n"
        "000007 000002\n"
        "000008 000001\n"
        "000009 000000\n"
        "000010 000001\n"
        "000011 000000\n"
        "# Total: 000000099\n"
        "# Min Latencies: 00002\n"
        "# Avg Latencies: 00004\n"
        "# Max Latencies: 07531\n"
        "# Histogram Overflows: 00001\n"
        "# Histogram Overflow at cycle number:\n"
        "# Thread 0: 00042\n"
        "\n";
    const CyclictestResult r = parse_cyclictest_histogram(text);
    EXPECT_EQ(r.samples, 100u);
    EXPECT_EQ(r.overflows, 1u);
    // Nearest rank: p50 = 50th smallest (cumulative 10, 50 at bucket 3), p99 = 99th (cumulative
    // 98 at 8, 99 at 10), max from cyclictest's own line.
    EXPECT_DOUBLE_EQ(r.p50_us, 3.0);
    EXPECT_DOUBLE_EQ(r.p99_us, 10.0);
    EXPECT_DOUBLE_EQ(r.max_us, 7531.0);
}

TEST(CyclictestHistogram, PercentileAmongTheOverflowsIsTheMaximum) {
    // 100 samples, 5 beyond the histogram: p99 (rank 99) is one of them, reported as max.
    const CyclictestResult r = parse_cyclictest_histogram(histogram_text({0, 50, 45}, 4321, 5));
    EXPECT_EQ(r.samples, 100u);
    EXPECT_EQ(r.overflows, 5u);
    EXPECT_DOUBLE_EQ(r.p50_us, 1.0);
    EXPECT_DOUBLE_EQ(r.p99_us, 4321.0);
    EXPECT_DOUBLE_EQ(r.max_us, 4321.0);
}

TEST(CyclictestHistogram, SameConventionAsTheMastersPercentile) {
    // Random histograms expanded into their samples: the parser's p50/p99 equal
    // vdc::master::percentile of those samples (what vdc-master reports for its own).
    std::mt19937 rng(5);
    for (int trial = 0; trial < 200; ++trial) {
        const std::size_t size = 1 + rng() % 60;
        std::vector<unsigned> counts(size);
        std::vector<double> samples;
        for (std::size_t b = 0; b < size; ++b) {
            counts[b] = rng() % 4 == 0 ? rng() % 50 : 0;
            samples.insert(samples.end(), counts[b], static_cast<double>(b));
        }
        if (samples.empty()) {
            counts[size - 1] = 1;
            samples.push_back(static_cast<double>(size - 1));
        }
        const auto max_us = static_cast<unsigned>(*std::max_element(samples.begin(), samples.end()));
        const CyclictestResult r = parse_cyclictest_histogram(histogram_text(counts, max_us, 0));
        ASSERT_EQ(r.samples, samples.size());
        EXPECT_DOUBLE_EQ(r.p50_us, vdc::support::percentile(samples, 50)) << "trial " << trial;
        EXPECT_DOUBLE_EQ(r.p99_us, vdc::support::percentile(samples, 99)) << "trial " << trial;
        EXPECT_DOUBLE_EQ(r.max_us, vdc::support::percentile(samples, 100)) << "trial " << trial;
    }
}

TEST(CyclictestHistogram, SumsThreadColumns) {
    const CyclictestResult r = parse_cyclictest_histogram(
        "# Histogram\n000000 000000\t000000\n000001 000003\t000001\n000002 000000\t000004\n"
        "# Max Latencies: 00002 00030\n# Histogram Overflows: 00000 00002\n");
    EXPECT_EQ(r.samples, 10u);
    EXPECT_EQ(r.overflows, 2u);
    EXPECT_DOUBLE_EQ(r.p50_us, 2.0);
    EXPECT_DOUBLE_EQ(r.max_us, 30.0);
}

TEST(CyclictestHistogram, RejectsWhatIsNotAHistogram) {
    EXPECT_THROW(parse_cyclictest_histogram(""), std::runtime_error);
    EXPECT_THROW(parse_cyclictest_histogram("T: 0 ( 1234) P:80 I:1000 C:   1000 Min: 2 Act: 3 Avg: 3 Max: 9\n"),
                 std::runtime_error);
    // Cut short: buckets but no summary lines.
    EXPECT_THROW(parse_cyclictest_histogram("# Histogram\n000000 000001\n000001 000002\n"), std::runtime_error);
    EXPECT_THROW(parse_cyclictest_histogram("# Histogram\n000000 0000x1\n# Max Latencies: 00001\n"), std::runtime_error);
}

TEST(CyclictestHistogram, CommandLine) {
    CyclictestOptions o;
    o.priority = 80;
    o.cpu = 1;
    o.interval_us = 500;
    o.duration_s = 2.0;
    const std::vector<std::string> a = Cyclictest::command(o, "/tmp/h.txt");
    const std::vector<std::string> want{"cyclictest",       "--quiet",          "--policy=fifo",
                                        "--priority=80",    "--affinity=1",     "--interval=500",
                                        "--histogram=10000", "--histfile=/tmp/h.txt", "--loops=4000",
                                        "--mlockall",       "--default-system"};
    EXPECT_EQ(a, want);
    o.duration_s = 0.0;  // until stop(): no --loops
    for (const std::string& s : Cyclictest::command(o, "/tmp/h.txt")) EXPECT_NE(s.rfind("--loops", 0), 0u) << s;
    o.priority = 0;
    EXPECT_THROW(Cyclictest::command(o, "/tmp/h.txt"), std::runtime_error);
}

TEST(CyclictestRun, TwoSecondsAtFifo80OnCpu1) {
    ASSERT_EQ(geteuid(), 0u) << "needs root (SCHED_FIFO, mlockall); CI runs as root";
    CyclictestOptions o;
    o.priority = 80;
    o.cpu = 1;
    o.interval_us = 1000;
    o.duration_s = 2.0;
    Cyclictest ct(o);
    ct.start();
    EXPECT_GT(ct.pid(), 0);
    // It ends by itself after its loops; allow for start-up and a loaded machine.
    const CyclictestResult r = ct.stop(std::chrono::milliseconds(2000 + 5000));
    const double expected = o.duration_s * 1e6 / o.interval_us;
    EXPECT_NEAR(static_cast<double>(r.samples), expected, 0.1 * expected);
    EXPECT_GT(r.p50_us, 0.0);
    EXPECT_LE(r.p50_us, r.p99_us);
    EXPECT_LE(r.p99_us, r.max_us);
    EXPECT_LE(r.overflows, r.samples);
    std::printf("cyclictest FIFO 80 CPU 1, 1000 us, 2 s: samples %llu, p50 %.0f us, p99 %.0f us, max %.0f us, "
                "overflows %llu\n",
                static_cast<unsigned long long>(r.samples), r.p50_us, r.p99_us, r.max_us,
                static_cast<unsigned long long>(r.overflows));
}

TEST(CyclictestRun, StopEndsAnOpenEndedRun) {
    ASSERT_EQ(geteuid(), 0u) << "needs root (SCHED_FIFO, mlockall); CI runs as root";
    CyclictestOptions o;
    o.duration_s = 0.0;  // until stop()
    Cyclictest ct(o);
    ct.start();
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    EXPECT_TRUE(ct.running());
    const CyclictestResult r = ct.stop();  // SIGTERM now: it still writes its histogram
    EXPECT_FALSE(ct.running());
    EXPECT_GT(r.samples, 50u);
    EXPECT_LE(r.p99_us, r.max_us);
}
