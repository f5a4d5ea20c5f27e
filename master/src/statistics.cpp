#include "vdcbus/master/statistics.hpp"

#include <algorithm>
#include <cmath>

namespace vdc::master {

void TrackingStats::add(std::span<const double> q, std::span<const double> q_d) {
    double ss = 0.0;
    const std::size_t n = std::min(q.size(), q_d.size());
    for (std::size_t k = 0; k < n; ++k) {
        const double e = q_d[k] - q[k];
        ss += e * e;
        max_abs_ = std::max(max_abs_, std::abs(e));
    }
    joints_ = n;
    sum_sq_.push_back(ss);
}

double TrackingStats::rms_range(std::size_t from, std::size_t to) const {
    if (to <= from || joints_ == 0) return 0.0;
    double s = 0.0;
    for (std::size_t i = from; i < to; ++i) s += sum_sq_[i];
    return std::sqrt(s / (static_cast<double>(to - from) * static_cast<double>(joints_)));
}
double TrackingStats::rms() const { return rms_range(0, sum_sq_.size()); }
double TrackingStats::rms_first_half() const { return rms_range(0, sum_sq_.size() / 2); }
double TrackingStats::rms_second_half() const { return rms_range(sum_sq_.size() / 2, sum_sq_.size()); }

}  // namespace vdc::master
