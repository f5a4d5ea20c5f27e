// vdc-hil's fault-injection options: --swap-module K@T[:DELAY] and --kill-module K@T, parsed
// and refused with the option, the form and the module range named.
#include <gtest/gtest.h>

#include <stdexcept>
#include <string>

#include "fault_plan.hpp"

namespace {

using vdc::hil::parse_module_kill;
using vdc::hil::parse_module_swap;
using vdc::hil::parse_master_stall;
using vdc::hil::parse_module_stall;
using vdc::hil::Stall;

std::string error_of(const std::string& text, int modules) {
    try {
        parse_module_swap(text, modules);
    } catch (const std::invalid_argument& e) {
        return e.what();
    }
    return "accepted";
}

TEST(HilFaultPlan, SwapWithDelay) {
    const auto s = parse_module_swap("3@5:1.5", 6);
    EXPECT_EQ(s.module, 3);
    EXPECT_DOUBLE_EQ(s.at_s, 5.0);
    EXPECT_DOUBLE_EQ(s.delay_s, 1.5);
}

TEST(HilFaultPlan, SwapDelayDefaultsToOneSecond) {
    const auto s = parse_module_swap("2@0.25", 6);
    EXPECT_EQ(s.module, 2);
    EXPECT_DOUBLE_EQ(s.at_s, 0.25);
    EXPECT_DOUBLE_EQ(s.delay_s, 1.0);
    EXPECT_DOUBLE_EQ(parse_module_swap("2@3:0", 6).delay_s, 0.0);
    EXPECT_DOUBLE_EQ(parse_module_swap("12@3.:2.", 12).delay_s, 2.0);
}

TEST(HilFaultPlan, SwapOutsideTheModuleRangeNamesTheRange) {
    EXPECT_EQ(error_of("7@1", 6), "--swap-module 7@1: module 7 is not in 1..6");
    EXPECT_EQ(error_of("0@1:1", 6), "--swap-module 0@1:1: module 0 is not in 1..6");
}

TEST(HilFaultPlan, SwapOfAnotherFormNamesTheForm) {
    const std::string form =
        ": expected K@T[:DELAY] (module K in 1..6, T seconds after the arm is enabled, the spare DELAY >= 0 s later, "
        "default 1; e.g. 3@5:1)";
    for (const char* bad : {"3", "3@", "@5", "3@5:", "3@-1", "3@5:-1", "3@5:x", "3@5:1:2", "3@nan", "3 @5", "x@1",
                            "3@1e3", "123@1"})
        EXPECT_EQ(error_of(bad, 6), "--swap-module " + std::string(bad) + form) << bad;
}

TEST(HilFaultPlan, KillKeepsItsForm) {
    const auto k = parse_module_kill("2@1.0", 3);
    EXPECT_EQ(k.module, 2);
    EXPECT_DOUBLE_EQ(k.at_s, 1.0);
    EXPECT_THROW(parse_module_kill("2@1:1", 3), std::invalid_argument);  // no delay for a kill
    EXPECT_THROW(parse_module_kill("4@1", 3), std::invalid_argument);
}

std::string stall_error(const std::string& text, bool master = false) {
    try {
        if (master)
            parse_master_stall(text);
        else
            parse_module_stall(text, 6);
    } catch (const std::invalid_argument& e) {
        return e.what();
    }
    return "accepted";
}

TEST(HilFaultPlan, StallsParseModuleTimeAndPeriods) {
    const Stall s = parse_module_stall("3@1.5:50", 6);
    EXPECT_EQ(s.module, 3);
    EXPECT_DOUBLE_EQ(s.at_s, 1.5);
    EXPECT_EQ(s.periods, 50u);
    const Stall m = parse_master_stall("2:5");
    EXPECT_EQ(m.module, 0);
    EXPECT_DOUBLE_EQ(m.at_s, 2.0);
    EXPECT_EQ(m.periods, 5u);
    EXPECT_EQ(parse_module_stall("1@0:100000", 6).periods, 100000u);
}

TEST(HilFaultPlan, StallsOutsideTheirRangesNameTheRange) {
    EXPECT_EQ(stall_error("7@1:5"), "--stall-module 7@1:5: module 7 is not in 1..6");
    EXPECT_EQ(stall_error("2@1:0"), "--stall-module 2@1:0: N = 0 periods is not in 1..100000");
    EXPECT_EQ(stall_error("2@1:100001"), "--stall-module 2@1:100001: N = 100001 periods is not in 1..100000");
    EXPECT_EQ(stall_error("2@1:99999999999"), "--stall-module 2@1:99999999999: N = 99999999999 periods is not in 1..100000");
    EXPECT_EQ(stall_error("1:0", true), "--stall-master 1:0: N = 0 periods is not in 1..100000");
    for (const char* bad : {"2@1", "2@1:", "@1:5", "2@-1:5", "2@1:5.5", "2@1:x", "2:5"})
        EXPECT_NE(stall_error(bad).find(": expected K@T:N (module K in 1..6"), std::string::npos) << bad;
    for (const char* bad : {"1", "1:", ":5", "2@1:5", "-1:5"})
        EXPECT_NE(stall_error(bad, true).find(": expected T:N (T seconds"), std::string::npos) << bad;
}

}  // namespace
