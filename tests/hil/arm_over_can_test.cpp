// The arm over CAN FD (label hil): vdc-hil --bus can, the master and every module daemon on one
// vcan in the root namespace, against vdc-hil --bus eth (the veth/bridge bus) with the same robot
// at the same rate, both in the same User-Mode Linux guest (this machine's kernel has no vcan;
// tools/uml/run-can-tests.sh runs it natively where the kernel has one).
//
// 25 Hz, lock-step arm: in the guest every system call goes through the host (~40 us, the clock
// included), so one wake-up of a daemon costs about a millisecond of its one CPU; at 50 Hz the
// Ethernet run (veth, bridge, a namespace per station) lost replies in most cycles and was held,
// while 25 Hz leaves both buses room. The budget allows far more on a real CAN FD 1M/5M bus
// (vdc-budget --bus canfd:1M/5M: 3 modules up to 486 Hz within 80 % of the period); what is
// checked here is the CAN path, not the guest's speed.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "uml_hil.hpp"

using namespace vdc::test;

namespace {

const std::string kSource = VDCBUS_SOURCE_DIR;

HilRun run_on(const std::string& bus) {
    return run_hil("bus-" + bus,
                   {"--bus", bus, "--robot", kSource + "/tests/canopen/geared3.yaml", "--duration", "5",
                    "--trajectory", "standard"},
                   "25");
}

}  // namespace

// Three modules on the standard trajectory for 5 s: tracking within 3x the Ethernet run's,
// teardown clean (the vcan removed), and on CAN each module at the address its node id gives
// (module K is node K), one B and one D a cycle each, nothing refused by the identity check.
TEST(ArmOverCan, ThreeModulesTrackWithinThreeTimesTheEthernetRun) {
    ensure_dev_shm();
    load_uml_net_modules();
    const HilRun eth = run_on("eth");
    ASSERT_TRUE(clean_exit(eth)) << describe(eth);
    const HilRun can = run_on("can");
    ASSERT_TRUE(clean_exit(can)) << describe(can);

    // 125 cycles each; a run that lost most of them to the guest's stalls says nothing.
    const StallFreeTracking e = stall_free_tracking(eth, 3), c = stall_free_tracking(can, 3);
    ASSERT_GE(e.rows, 75u) << describe(eth);
    ASSERT_GE(c.rows, 75u) << describe(can);
    const double eth_rms = e.rms, can_rms = c.rms;
    std::printf("[ figures  ] 3 modules, 25 Hz, 5 s: Ethernet RMS %.3g rad on %zu stall-free cycles (all: %.3g), "
                "CAN FD RMS %.3g on %zu (all: %.3g): ratio %.2f; comm p50 %.0f / %.0f us\n",
                eth_rms, e.rows, eth.report["tracking_rms_rad"].get<double>(), can_rms, c.rows,
                can.report["tracking_rms_rad"].get<double>(), can_rms / eth_rms,
                eth.report["comm_us"]["p50"].get<double>(), can.report["comm_us"]["p50"].get<double>());
    EXPECT_LE(can_rms, 3.0 * eth_rms);

    // On CAN: module K answered as node K (its address), and the master kept every reply it got
    // (a reply on another node's identifier would be dropped by the transport and show as lost).
    const auto cycles = can.report["cycles"].get<long>();
    ASSERT_GE(cycles, 100);
    for (int k = 1; k <= 3; ++k) {
        const json& d = can.report["module_diagnostics"][k - 1];
        ASSERT_TRUE(d.is_object()) << can.report["module_diagnostics"].dump();
        EXPECT_EQ(d["address"].get<int>(), k) << d.dump();
        // One B and one D per cycle for this module, each its own message on CAN.
        const json& c = d["counters"];
        EXPECT_GE(c["b_received"].get<long>(), cycles - 20) << c.dump();
        EXPECT_GE(c["d_received"].get<long>(), cycles - 20) << c.dump();
        EXPECT_EQ(c["not_addressed"].get<long>(), 0) << "the kernel's filters pass a module only its own frames: "
                                                     << c.dump();
    }
    EXPECT_EQ(can.report["lost_replies"]["total"].get<long>() <= cycles / 10, true) << describe(can);
}

// Hot swap on CAN, with the bus key (every frame tagged, session keys): module 2's node is
// replaced at 3 s by a spare (the same node id: on CAN a spare takes its position's id), which
// the held master reads, checks and configures into the session under a key made from the
// spare's own nonce, and the arm resumes. Tracking after the resume within 2x before (the same
// bound as the Ethernet swap test); the spare's serial is the one reported; no frame of the
// run refused for its tag on either side.
TEST(ArmOverCan, ASwappedModuleIsReplacedOnItsNodeIdAndKeyedIntoTheSessionAndTheArmResumes) {
    ensure_dev_shm();
    const HilRun r = run_hil("bus-can-swap",
                             {"--bus", "can", "--robot", kSource + "/tests/canopen/geared3.yaml", "--duration", "10",
                              "--swap-module", "2@3:1", "--auth", "required"},
                             "25");
    ASSERT_TRUE(clean_exit(r)) << describe(r);
    ASSERT_EQ(r.report["recovery"].size(), 1u) << r.report["recovery"].dump();
    const json& s = r.report["recovery"][0];
    EXPECT_EQ(s["replacement"], "accepted") << s.dump();
    EXPECT_EQ(s["serial_after"], "m2-r1") << s.dump();
    const double before = s["tracking_rms_before_rad"].get<double>(), after = s["tracking_rms_after_rad"].get<double>();
    std::printf("[ figures  ] CAN swap: held %.3f s, tracking RMS before %.3g after %.3g rad\n",
                s["time_held_s"].get<double>(), before, after);
    EXPECT_LE(after, 2.0 * before) << s.dump();
    EXPECT_EQ(r.report["auth"], "required");
    const json& m = r.report["master_side"];
    for (const char* c : {"auth_no_tag", "auth_wrong_key", "auth_bad_tag", "auth_no_session", "management_not_newer"})
        EXPECT_EQ(m[c].get<long>(), 0) << c << ": " << m.dump();
    for (const json& d : r.report["module_diagnostics"]) {
        ASSERT_TRUE(d.is_object()) << r.report["module_diagnostics"].dump();
        const json& c = d["counters"];
        // (auth_no_session moves on the spare: the held arm's A requests reach it before its CONFIGURE.)
        for (const char* n : {"auth_no_tag", "auth_wrong_key", "auth_bad_tag", "auth_unconfirmed", "management_not_newer"})
            EXPECT_EQ(c[n].get<long>(), 0) << n << ": " << c.dump();
    }
}
