// The floor measurement (tools/vdc_hil/src/floor.hpp) on a real 3-module bus of namespaces:
// functional facts only (every cycle ran, replies arrive, the statistics are ordered, four
// exchanges cost more than one) and a clean teardown; no timing thresholds. Root only, and it
// fails without root instead of skipping: CI runs it as root, a skip would hide a broken set-up.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <string>

#include "debris.hpp"
#include "floor.hpp"
#include "naming.hpp"
#include "topology.hpp"

namespace {
namespace fs = std::filesystem;
using vdc::hil::FloorStats;

void expect_ordered(const FloorStats& s, const char* pattern) {
    EXPECT_GT(s.p50_us, 0.0) << pattern;
    EXPECT_LE(s.p50_us, s.p99_us) << pattern;
    EXPECT_LE(s.p99_us, s.max_us) << pattern;
}

// The payloads are the encoders' message lengths; the replies padded to 46 bytes.
TEST(HilFloor, Compact16PayloadsAreTheRealMessageSizes) {
    const vdc::hil::FloorPayloads p = vdc::hil::compact16_payloads(3);
    EXPECT_EQ(p.a_request, 16u + 2 + 4);          // header, first/count, CRC
    EXPECT_EQ(p.a_reply, 46u);                    // 16 + 5 + 4 = 25, padded
    EXPECT_EQ(p.b, 16u + 2 + 3 * 34 + 4);
    EXPECT_EQ(p.c_reply, 46u);                    // 16 + 14 + 4 = 34, padded
    EXPECT_EQ(p.d, 16u + 2 + 3 * 4 + 4);
    EXPECT_THROW(vdc::hil::compact16_payloads(0), std::runtime_error);
    EXPECT_EQ(vdc::hil::compact16_payloads(32).b, 16u + 2 + 32 * 34 + 4);  // still one frame
    // 64 modules: vdc-master's limit, but B (2 + 64·34 bytes) no longer fits one 1500-byte frame,
    // and the floor sends B as one frame; beyond 64 is beyond vdc-master.
    EXPECT_THROW(vdc::hil::compact16_payloads(64), std::runtime_error);
    EXPECT_THROW(vdc::hil::compact16_payloads(65), std::runtime_error);
}

TEST(HilFloor, ThreeModulesMeasureAndTearDown) {
    ASSERT_EQ(::geteuid(), 0u) << "this test needs root (network namespaces, veth, a bridge, SCHED_FIFO); "
                                  "CI runs it as root: run it as root";
    constexpr int n = 3;
    constexpr std::size_t cycles = 300;
    const pid_t owner = ::getpid();
    // A bridge of our own: vdc-hil (vdcbr0) or a bench run may be using the machine too.
    const std::string bridge = "vdcflt" + std::to_string(owner % 1000000);
    vdc::hil::FloorResult r;
    std::string error;
    std::vector<std::string> problems;
    {
        vdc::hil::Topology topo(owner, bridge, n);
        vdc::hil::FloorOptions o;
        o.master_netns = topo.master_ns();
        for (int k = 1; k <= n; ++k) o.module_netns.push_back(topo.module_ns(k));
        o.rate_hz = 1000;
        o.cycles = cycles;
        try {
            r = vdc::hil::measure_floor(o);
        } catch (const std::exception& e) {
            error = e.what();
        }
        problems = topo.teardown();
    }
    // Teardown first, so a failed measurement still proves it leaves nothing.
    EXPECT_TRUE(problems.empty()) << problems.front();
    const vdc::hil::Leftovers left = vdc::hil::scan_leftovers(owner);
    EXPECT_TRUE(left.empty()) << "left: " << left.describe();
    EXPECT_FALSE(fs::exists("/sys/class/net/" + bridge)) << "bridge " << bridge << " left behind";
    std::error_code ec;
    for (const auto& e : fs::directory_iterator("/run/netns", ec))
        EXPECT_NE(e.path().filename().string().rfind(vdc::hil::run_prefix(owner) + "-", 0), 0u) << e.path();

    ASSERT_TRUE(error.empty()) << error;
    EXPECT_EQ(r.one_to_n.cycles, cycles);
    EXPECT_EQ(r.four_exchanges.cycles, cycles);
    // Each cycle awaits n replies (one_to_n) or 2n (A and C). What is lost with no work at all
    // is what the VM's stalls take (a reply is lost when the master wakes after its deadline):
    // 0-1.8 % in quiet CI runs, 3.5-3.8 % in a noisy one, 8 % once during a build. That is a
    // timing figure (docs/results.md), not this test's; the functional bound is that the bus
    // works: a dead module alone would lose 1/n = 33 % of them, a bus that does not work all.
    EXPECT_LE(r.one_to_n.lost_replies, 0.20 * n * cycles);
    EXPECT_LE(r.four_exchanges.lost_replies, 0.20 * 2 * n * cycles);
    expect_ordered(r.one_to_n, "one_to_n");
    expect_ordered(r.four_exchanges, "four_exchanges");
    EXPECT_GT(r.four_exchanges.p50_us, r.one_to_n.p50_us);
    EXPECT_EQ(r.payload.b, vdc::hil::compact16_payloads(n).b);
}

}  // namespace
