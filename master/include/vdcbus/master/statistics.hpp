// Statistics of a run, computed by the logger thread (never on the real-time thread).
// Percentiles: support::percentile (rt/include/vdcbus/support/percentile.hpp).
#pragma once
#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include "vdcbus/master/limits.hpp"

namespace vdc::master {

// Tracking error accumulated per cycle; first/second half split by cycle index.
class TrackingStats {
public:
    void add(std::span<const double> q, std::span<const double> q_d);
    void reserve(std::size_t cycles) { sum_sq_.reserve(cycles); }
    std::size_t cycles() const { return sum_sq_.size(); }
    double rms() const;               // over all joints and cycles, rad
    double max_abs() const { return max_abs_; }
    double rms_first_half() const;    // cycles [0, N/2)
    double rms_second_half() const;   // cycles [N/2, N)

private:
    double rms_range(std::size_t from, std::size_t to) const;
    std::vector<double> sum_sq_;  // per cycle: Σ_k e_k²
    std::size_t joints_ = 0;
    double max_abs_ = 0.0;
};

}  // namespace vdc::master
