#include <gtest/gtest.h>

#include <cmath>

#include "vdcbus/master/statistics.hpp"

using namespace vdc::master;

// Percentiles: tests/support/support_test.cpp (support::percentile).

TEST(Statistics, TrackingRmsHalves) {
    TrackingStats s;
    // Two joints; errors 0.2 in the first two cycles, 0.1 in the last two.
    for (double e : {0.2, 0.2, 0.1, 0.1}) {
        const std::vector<double> q{0.0, 1.0}, qd{e, 1.0 - e};
        s.add(q, qd);
    }
    EXPECT_NEAR(s.rms_first_half(), 0.2, 1e-15);
    EXPECT_NEAR(s.rms_second_half(), 0.1, 1e-15);
    EXPECT_NEAR(s.rms(), std::sqrt((0.04 + 0.01) / 2), 1e-15);
    EXPECT_DOUBLE_EQ(s.max_abs(), 0.2);
}
