// The project's one percentile: nearest rank, as vdc-master's summary has always reported it.
#pragma once
#include <cstdint>
#include <span>

namespace vdc::support {

// Nearest-rank percentile (p in [0, 100], clamped) of unsorted samples: the smallest sample with
// at least p % of the samples at or below it; 0 for an empty set. Sorts a copy: call it at the
// end of a run, never on a real-time thread.
double percentile(std::span<const double> samples, double p);

// The same on samples already sorted ascending (several percentiles of one large set).
double percentile_of_sorted(std::span<const double> sorted, double p);

// The 1-based rank both use: ceil(p/100 · n), at least 1 (for n > 0), at most n. For data
// that is not a list of samples (a histogram: the value of the rank-th smallest sample).
std::uint64_t nearest_rank(std::uint64_t n, double p);

}  // namespace vdc::support
