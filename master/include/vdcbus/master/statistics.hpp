// Statistics of a run, computed by the logger thread (never on the real-time thread).
#pragma once
#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include "vdcbus/master/limits.hpp"

namespace vdc::master {

// Nearest-rank percentile (p in [0, 100]) of unsorted samples; 0 for an empty set.
// Sorts a copy: call it at the end of a run, not per cycle.
double percentile(std::span<const double> samples, double p);

// Tracking error accumulated per cycle; first/second half split by cycle index.
class TrackingStats {
public:
    void add(std::span<const double> q, std::span<const double> q_d);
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
