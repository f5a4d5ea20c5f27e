#include <gtest/gtest.h>

#include "vdcbus/master/reply_tracker.hpp"

using namespace vdc::master;

TEST(ReplyTracker, HoldsForHoldCyclesThenLost) {
    ReplyTracker t;
    t.reset(3);
    const std::uint32_t hold = 3;
    // Module index 1 never answers; 0 and 2 always do.
    for (std::uint32_t cycle = 1; cycle <= hold + 1; ++cycle) {
        t.begin_cycle();
        EXPECT_TRUE(t.mark(0));
        EXPECT_FALSE(t.mark(0));  // duplicate
        EXPECT_TRUE(t.mark(2));
        EXPECT_EQ(t.outstanding(), 1u);
        EXPECT_EQ(t.end_cycle(), 0b010u);
        if (cycle <= hold)
            EXPECT_EQ(t.lost(hold), -1) << "held in cycle " << cycle;
        else
            EXPECT_EQ(t.lost(hold), 1);
    }
    EXPECT_EQ(t.consecutive(1), hold + 1);
    EXPECT_EQ(t.total(1), hold + 1);
    // An answer resets the run of misses, not the total.
    t.begin_cycle();
    t.mark(0);
    t.mark(1);
    t.mark(2);
    EXPECT_EQ(t.end_cycle(), 0u);
    EXPECT_EQ(t.lost(hold), -1);
    EXPECT_EQ(t.total(1), hold + 1);
    EXPECT_FALSE(t.mark(7));
}
