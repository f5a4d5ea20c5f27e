// vdc-impair's SPEC grammar (tools/vdc_impair/src/spec.hpp), its per-direction queue
// (lane.hpp) fed frames of the test's own, and vdc-hil's --impair TARGET:SPEC plan
// (tools/vdc_hil/src/impair.hpp). Pure: no sockets, no privileges.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include "impair.hpp"
#include "lane.hpp"
#include "spec.hpp"

namespace {
using vdc::impair::ImpairSpec;
using vdc::impair::Lane;
using vdc::impair::parse_spec;
using vdc::impair::SpecError;

std::string error_of(const std::string& spec) {
    try {
        parse_spec(spec);
    } catch (const SpecError& e) {
        return e.what();
    }
    return "accepted";
}

TEST(ImpairSpec, EveryKeyWithItsUnit) {
    const ImpairSpec s = parse_spec("drop=5%,delay=200us,jitter=100us,dup=1%,reorder=0.5%,corrupt=0.1%");
    EXPECT_DOUBLE_EQ(s.drop_pct, 5.0);
    EXPECT_EQ(s.delay_ns, 200'000);
    EXPECT_EQ(s.jitter_ns, 100'000);
    EXPECT_DOUBLE_EQ(s.dup_pct, 1.0);
    EXPECT_DOUBLE_EQ(s.reorder_pct, 0.5);
    EXPECT_DOUBLE_EQ(s.corrupt_pct, 0.1);
    EXPECT_EQ(parse_spec("delay=2ms").delay_ns, 2'000'000);
    EXPECT_EQ(parse_spec("delay=1s").delay_ns, 1'000'000'000);
    EXPECT_EQ(parse_spec("delay=0.5us").delay_ns, 500);
    EXPECT_DOUBLE_EQ(parse_spec("drop=20").drop_pct, 20.0);  // '%' optional
    EXPECT_DOUBLE_EQ(parse_spec(" drop = 100% ").drop_pct, 100.0);
    EXPECT_TRUE(parse_spec("drop=0%").none());
    EXPECT_TRUE(parse_spec("drop=5%").drop_only());
    EXPECT_FALSE(parse_spec("drop=5%,dup=1%").drop_only());
    EXPECT_FALSE(parse_spec("delay=1ms").drop_only());
}

TEST(ImpairSpec, RefusalsNameTheKeyAndTheRange) {
    EXPECT_NE(error_of("drop=101%").find("drop is a percentage in [0, 100]"), std::string::npos) << error_of("drop=101%");
    EXPECT_NE(error_of("dup=-1%").find("dup is a percentage in [0, 100]"), std::string::npos);
    EXPECT_NE(error_of("corrupt=1e-3").find("corrupt is a percentage"), std::string::npos);
    EXPECT_NE(error_of("reorder=nan").find("reorder is a percentage"), std::string::npos);
    EXPECT_NE(error_of("delay=2s").find("delay is a duration in [0, 1 s]"), std::string::npos);
    EXPECT_NE(error_of("delay=1001ms").find("[0, 1 s]"), std::string::npos);
    EXPECT_NE(error_of("delay=200").find("with a unit us, ms or s"), std::string::npos);
    EXPECT_NE(error_of("jitter=10us").find("needs a delay"), std::string::npos);
    EXPECT_NE(error_of("delay=100us,jitter=200us").find("at most the delay (100us)"), std::string::npos);
    EXPECT_NE(error_of("loss=5%").find("unknown key loss"), std::string::npos);
    EXPECT_NE(error_of("drop=1%,drop=2%").find("drop given twice"), std::string::npos);
    EXPECT_NE(error_of("drop").find("expected KEY=VALUE"), std::string::npos);
    EXPECT_NE(error_of("drop=1%,").find("empty item"), std::string::npos);
    EXPECT_NE(error_of("").find("empty SPEC"), std::string::npos);
}

TEST(ImpairSpec, CanonicalTextRoundTrips) {
    for (const char* t : {"drop=5%", "delay=200us,jitter=100us", "dup=1%,reorder=1%,corrupt=0.1%", "delay=1.5us",
                          "drop=33.333%,delay=1000000us"}) {
        const ImpairSpec s = parse_spec(t);
        EXPECT_EQ(parse_spec(vdc::impair::to_string(s)), s) << t << " -> " << vdc::impair::to_string(s);
    }
    EXPECT_EQ(vdc::impair::to_string(parse_spec("jitter=100us,delay=0.2ms")), "delay=200us,jitter=100us");
    EXPECT_EQ(vdc::impair::to_string(ImpairSpec{}), "none");
}

// A 64-byte frame with its index in the payload.
std::vector<std::uint8_t> frame(std::uint32_t i) {
    std::vector<std::uint8_t> f(64, 0xa5);
    std::memcpy(f.data() + 14, &i, 4);
    return f;
}
std::uint32_t index_of(std::span<const std::uint8_t> f) {
    std::uint32_t i = 0;
    std::memcpy(&i, f.data() + 14, 4);
    return i;
}

// Feeds n frames 1 µs apart, releasing as time goes; returns the indices sent, in order.
std::vector<std::uint32_t> run_lane(Lane& lane, std::uint32_t n, std::int64_t tail_ns = 20'000'000) {
    std::vector<std::uint32_t> out;
    auto send = [&](std::span<const std::uint8_t> f) {
        out.push_back(index_of(f));
        return true;
    };
    std::int64_t t = 0;
    for (std::uint32_t i = 0; i < n; ++i, t += 1000) {
        lane.release(t, send);
        auto buf = lane.receive_buffer();
        if (buf.empty()) {
            lane.refuse_full();
            continue;
        }
        const auto f = frame(i);
        std::memcpy(buf.data(), f.data(), f.size());
        lane.accept(f.size(), t);
    }
    for (std::int64_t end = t + tail_ns; t <= end; t += 1000) lane.release(t, send);
    return out;
}

// 4 sigma of a binomial count: a correct lane fails it about once in 16000 seeds; the seeds
// here are fixed, so the check is exact for them and a wrong rate (e.g. per mille) fails.
void expect_binomial(std::uint64_t count, double n, double p, const char* what) {
    const double sigma = std::sqrt(n * p * (1 - p));
    EXPECT_NEAR(static_cast<double>(count), n * p, 4 * sigma) << what;
}

TEST(ImpairLane, RatesAreTheSpecsWithinFourSigma) {
    Lane lane(parse_spec("drop=5%,dup=2%,corrupt=3%"), 11, 64);
    const auto out = run_lane(lane, 20000);
    const auto& c = lane.counters();
    EXPECT_EQ(c.received, 20000u);
    expect_binomial(c.dropped, 20000, 0.05, "dropped");
    expect_binomial(c.duplicated, 20000 * 0.95, 0.02, "duplicated");
    expect_binomial(c.corrupted, 20000 * 0.95, 0.03, "corrupted");
    EXPECT_EQ(out.size(), 20000 - c.dropped + c.duplicated);
    EXPECT_EQ(c.forwarded, out.size());
    EXPECT_EQ(c.queue_full, 0u);
    EXPECT_EQ(lane.in_flight(), 0u);
}

TEST(ImpairLane, CorruptFlipsExactlyOneBitAfterTheEthernetHeader) {
    Lane lane(parse_spec("corrupt=100%"), 3, 8);
    int flipped_bits = 0, header_changes = 0;
    auto send = [&](std::span<const std::uint8_t> f) {
        const auto ref = frame(0);
        for (std::size_t i = 0; i < f.size(); ++i) {
            const int d = __builtin_popcount(static_cast<unsigned>(f[i] ^ ref[i]));
            flipped_bits += d;
            if (i < 14 && d) ++header_changes;
        }
        return true;
    };
    for (int i = 0; i < 500; ++i) {
        auto buf = lane.receive_buffer();
        const auto f = frame(0);
        std::memcpy(buf.data(), f.data(), f.size());
        lane.accept(f.size(), i);
        lane.release(i, send);
    }
    EXPECT_EQ(flipped_bits, 500);
    EXPECT_EQ(header_changes, 0);
    EXPECT_EQ(lane.counters().corrupted, 500u);
}

TEST(ImpairLane, DelayAndJitterSetTheReleaseTime) {
    Lane lane(parse_spec("delay=200us,jitter=100us"), 5, 1024);
    std::vector<std::int64_t> delays;
    std::int64_t now = 0;
    auto send = [&](std::span<const std::uint8_t> f) {
        delays.push_back(now - static_cast<std::int64_t>(index_of(f)) * 1000);
        return true;
    };
    for (std::uint32_t i = 0; i < 5000; ++i) {
        for (; now < std::int64_t{i} * 1000; now += 100) lane.release(now, send);
        auto buf = lane.receive_buffer();
        const auto f = frame(i);
        std::memcpy(buf.data(), f.data(), f.size());
        lane.accept(f.size(), std::int64_t{i} * 1000);
    }
    for (std::int64_t end = now + 1'000'000; now < end; now += 100) lane.release(now, send);
    ASSERT_EQ(delays.size(), 5000u);
    // Released on a 100 ns grid: each delay is its draw rounded up to it.
    for (auto d : delays) {
        EXPECT_GE(d, 100'000);
        EXPECT_LE(d, 300'100);
    }
    std::sort(delays.begin(), delays.end());
    EXPECT_NEAR(static_cast<double>(delays[2500]), 200'000, 6'000);  // median of U(100, 300) µs, 5000 draws
    EXPECT_EQ(lane.counters().delayed, 5000u);
}

TEST(ImpairLane, AReorderedFrameLeavesRightAfterTheNextOne) {
    Lane lane(parse_spec("reorder=10%"), 9, 16);
    const auto out = run_lane(lane, 2000);
    ASSERT_EQ(out.size(), 2000u);
    std::size_t swaps = 0;
    for (std::size_t i = 0; i + 1 < out.size(); ++i)
        if (out[i] > out[i + 1]) {
            EXPECT_EQ(out[i], out[i + 1] + 1) << "at " << i;  // only neighbours trade places
            ++swaps;
        }
    EXPECT_EQ(swaps, lane.counters().reordered);
    expect_binomial(lane.counters().reordered, 2000, 0.1 * 0.9, "reordered");  // a held frame's follower is not held
}

TEST(ImpairLane, AFullQueueDropsAndCounts) {
    Lane lane(parse_spec("delay=1ms"), 1, 10);
    const auto out = run_lane(lane, 100);  // 100 frames within 100 µs, each held 1 ms: only 10 fit
    EXPECT_EQ(lane.counters().queue_full, 90u);
    EXPECT_EQ(out.size(), 10u);
}

TEST(ImpairLane, TheSameSeedGivesTheSamePattern) {
    const ImpairSpec s = parse_spec("drop=20%,dup=5%,reorder=5%,corrupt=5%");
    Lane a(s, 42, 64), b(s, 42, 64), c(s, 43, 64);
    const auto pa = run_lane(a, 5000), pb = run_lane(b, 5000), pc = run_lane(c, 5000);
    EXPECT_EQ(pa, pb);
    EXPECT_NE(pa, pc);
}

TEST(HilImpairPlan, TargetsExpandToLinks) {
    const auto p = vdc::hil::plan_impairments({"k3:drop=5%", "m:delay=200us,jitter=100us"}, 3);
    ASSERT_EQ(p.size(), 2u);
    EXPECT_EQ(p[0].target(), "m");
    EXPECT_EQ(p[0].spec.delay_ns, 200'000);
    EXPECT_EQ(p[1].target(), "k3");
    EXPECT_DOUBLE_EQ(p[1].spec.drop_pct, 5.0);
    const auto all = vdc::hil::plan_impairments({"all:dup=1%"}, 3);
    ASSERT_EQ(all.size(), 4u);
    for (int k = 0; k <= 3; ++k) EXPECT_EQ(all[static_cast<std::size_t>(k)].module, k);
    EXPECT_NE(vdc::hil::impair_seed(1, 2), vdc::hil::impair_seed(1, 3));
    EXPECT_NE(vdc::hil::impair_seed(1, 2), vdc::hil::impair_seed(2, 2));
}

std::string plan_error(const std::vector<std::string>& args) {
    try {
        vdc::hil::plan_impairments(args, 3);
    } catch (const std::invalid_argument& e) {
        return e.what();
    }
    return "accepted";
}

TEST(HilImpairPlan, RefusalsNameTheArgument) {
    EXPECT_NE(plan_error({"k4:drop=5%"}).find("--impair k4:drop=5%: TARGET k4: allowed m (the master's link), k1..k3"),
              std::string::npos)
        << plan_error({"k4:drop=5%"});
    EXPECT_NE(plan_error({"k0:drop=5%"}).find("TARGET k0"), std::string::npos);
    EXPECT_NE(plan_error({"x:drop=5%"}).find("TARGET x"), std::string::npos);
    EXPECT_NE(plan_error({"drop=5%"}).find("expected TARGET:SPEC"), std::string::npos);
    EXPECT_NE(plan_error({"k2:drop=500%"}).find("--impair k2:drop=500%: drop=500%: drop is a percentage"),
              std::string::npos);
    EXPECT_NE(plan_error({"all:dup=1%", "k2:drop=5%"}).find("link k2 is already impaired by --impair all:dup=1%"),
              std::string::npos);
}

}  // namespace
