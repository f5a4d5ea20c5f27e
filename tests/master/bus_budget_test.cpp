// The master's bus budget check (master/bus_budget.hpp): a cycle the bus can carry passes, one
// it cannot is refused with the largest module count and the highest rate that fit, which are
// the boundary: the next module or a rate a little above is refused, those numbers pass. And
// vdc-master exits 2 with that text before it opens the bus.
#include <gtest/gtest.h>

#include <cstdio>
#include <string>
#include <tuple>
#include <utility>

#include "command_output.hpp"
#include "vdcbus/master/bus_budget.hpp"

using namespace vdc;
namespace p = vdc::proto;

namespace {
const p::Bus kEth10{p::BusKind::eth, 10e6, 10e6};
const p::Bus kEth100{p::BusKind::eth, 100e6, 100e6};
constexpr double kA = 0.35, kC = 0.8;  // MasterOptions' deadline fractions
}  // namespace

TEST(BusBudget, SixModulesAt1kHzFitOn100MbitNotOn10) {
    EXPECT_FALSE(master::bus_cannot_carry(kEth100, p::Profile::compact16, 6, 1000, kA, kC));
    const auto why = master::bus_cannot_carry(kEth10, p::Profile::compact16, 6, 1000, kA, kC);
    ASSERT_TRUE(why);
    // compute_budget's own figures: 1152 us a cycle, 470.4 us for the A exchange on 10 Mbit/s.
    const auto b = p::compute_budget(kEth10, p::Profile::compact16, 6, 1000).value;
    EXPECT_NEAR(b.wire_us_per_cycle, 1152.0, 1e-6);
    EXPECT_NE(why->find("need 1152.0 us"), std::string::npos) << *why;
    EXPECT_NE(why->find("the A exchange 470.4 us"), std::string::npos) << *why;
    EXPECT_NE(why->find("vdc-budget --bus eth10 --modules 6 --rate 1000"), std::string::npos) << *why;
}

TEST(BusBudget, TheNumbersNamedAreTheBoundary) {
    const auto why = master::bus_cannot_carry(kEth10, p::Profile::compact16, 6, 1000, kA, kC);
    ASSERT_TRUE(why);
    // "at most 3 modules fit", "6 modules fit up to 694 Hz": both pass, one more of either fails.
    EXPECT_NE(why->find("at most 3 modules fit"), std::string::npos) << *why;
    EXPECT_NE(why->find("fit up to 694 Hz"), std::string::npos) << *why;
    EXPECT_FALSE(master::bus_cannot_carry(kEth10, p::Profile::compact16, 3, 1000, kA, kC));
    EXPECT_TRUE(master::bus_cannot_carry(kEth10, p::Profile::compact16, 4, 1000, kA, kC));
    EXPECT_FALSE(master::bus_cannot_carry(kEth10, p::Profile::compact16, 6, 694, kA, kC));
    EXPECT_TRUE(master::bus_cannot_carry(kEth10, p::Profile::compact16, 6, 695, kA, kC));
    // The A exchange binds here: 0.35 / 470.4 us = 744 Hz, 0.8 / 1152 us = 694 Hz; with a
    // tighter A deadline the A part decides.
    EXPECT_TRUE(master::bus_cannot_carry(kEth10, p::Profile::compact16, 6, 694, 0.3, kC));
}

TEST(BusBudget, ACountTheBusCannotAddressIsRefused) {
    const auto why = master::bus_cannot_carry(kEth100, p::Profile::compact16, 255, 100, kA, kC);
    ASSERT_TRUE(why);
    EXPECT_NE(why->find("1-254 modules"), std::string::npos) << *why;
}

TEST(BusBudget, VdcMasterRefusesTheRateWithExit2BeforeOpeningTheBus) {
    const std::string cmd = std::string(VDC_MASTER_BIN) + " --interface vdc-no-such-if --robot " + VDCBUS_SOURCE_DIR +
                            "/robots/demo6.yaml --rate 1000 --duration 1 --link-speed 10 2>&1";
    std::string out;
    FILE* f = popen(cmd.c_str(), "r");
    ASSERT_NE(f, nullptr);
    char buf[1024];
    while (std::fgets(buf, sizeof buf, f)) out += buf;
    const int st = pclose(f);
    ASSERT_TRUE(WIFEXITED(st)) << out;
    EXPECT_EQ(WEXITSTATUS(st), 2) << out;
    EXPECT_NE(out.find("the bus cannot carry this cycle: 6 modules at 1000 Hz"), std::string::npos) << out;
    EXPECT_NE(out.find("at most 3 modules fit"), std::string::npos) << out;
    EXPECT_EQ(out.find("vdc-no-such-if: no such"), std::string::npos) << "the bus was opened first: " << out;
}

namespace {
// vdc-master with `args`: its exit status and what it printed.
std::pair<int, std::string> master_cli(const std::string& args) {
    return vdc::test::command_output(std::string(VDC_MASTER_BIN) + " " + args);
}
}  // namespace

// The bus is one option: a missing or unknown one is a usage error (2) naming what is allowed;
// --interface is --bus eth:; a CAN interface that does not exist fails at the bus (1), by name.
TEST(BusBudget, VdcMasterTakesTheBusAsOneOption) {
    const std::string rest = " --robot " + std::string(VDCBUS_SOURCE_DIR) + "/robots/demo6.yaml --rate 100 --duration 1";
    auto [code, out] = master_cli(rest);
    EXPECT_EQ(code, 2) << out;
    EXPECT_NE(out.find("the bus is required: --bus eth:IFACE|can:IFACE"), std::string::npos) << out;
    std::tie(code, out) = master_cli("--bus usb:ttyACM0" + rest);
    EXPECT_EQ(code, 2) << out;
    EXPECT_NE(out.find("allowed eth:IFACE (raw Ethernet) or can:IFACE"), std::string::npos) << out;
    std::tie(code, out) = master_cli("--bus eth:a --interface b" + rest);
    EXPECT_EQ(code, 2) << out;
    std::tie(code, out) = master_cli("--bus can:vdcnocan0 --can-bitrate 1M/5M" + rest);
    EXPECT_EQ(code, 1) << out;
    EXPECT_NE(out.find("vdcnocan0"), std::string::npos) << out;
}
