// vdc-hil's fault-injection options: --swap-module K@T[:DELAY] and --kill-module K@T, parsed
// and refused with the option, the form and the module range named.
#include <gtest/gtest.h>

#include <stdexcept>
#include <string>

#include "fault_plan.hpp"

namespace {

using vdc::hil::parse_module_kill;
using vdc::hil::parse_module_swap;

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

}  // namespace
