#include <gtest/gtest.h>

#include <cmath>

#include "vdcbus/master/statistics.hpp"

using namespace vdc::master;

TEST(Statistics, NearestRankPercentiles) {
    std::vector<double> v;
    for (int i = 1000; i >= 1; --i) v.push_back(i);  // unsorted on purpose
    EXPECT_DOUBLE_EQ(percentile(v, 50), 500);
    EXPECT_DOUBLE_EQ(percentile(v, 99), 990);
    EXPECT_DOUBLE_EQ(percentile(v, 99.9), 999);
    EXPECT_DOUBLE_EQ(percentile(v, 100), 1000);
    EXPECT_DOUBLE_EQ(percentile(v, 0), 1);
    EXPECT_DOUBLE_EQ(percentile(std::vector<double>{}, 50), 0);
}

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
