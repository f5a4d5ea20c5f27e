#include "vdcbus/support/percentile.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

namespace vdc::support {

std::uint64_t nearest_rank(std::uint64_t n, double p) {
    p = std::clamp(p, 0.0, 100.0);
    // The 1e-9 keeps 99.9 % of 1000 at 999 where rounding gives 999.0000001.
    const auto rank = static_cast<std::uint64_t>(std::ceil(p / 100.0 * static_cast<double>(n) - 1e-9));
    return std::clamp<std::uint64_t>(rank, 1, n == 0 ? 1 : n);
}

double percentile_of_sorted(std::span<const double> s, double p) {
    if (s.empty()) return 0.0;
    return s[nearest_rank(s.size(), p) - 1];
}

double percentile(std::span<const double> samples, double p) {
    std::vector<double> s(samples.begin(), samples.end());
    std::sort(s.begin(), s.end());
    return percentile_of_sorted(s, p);
}

}  // namespace vdc::support
