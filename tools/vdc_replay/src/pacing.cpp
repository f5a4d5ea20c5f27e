#include "pacing.hpp"

#include <cmath>

namespace vdc::replay {

std::int64_t due_ns(const Pacing& p, std::int64_t start_ns, std::int64_t first_capture_ns, std::int64_t capture_ns,
                    std::uint64_t index) {
    switch (p.mode) {
        case Pacing::Mode::fast: return start_ns;
        case Pacing::Mode::timed: {
            const std::int64_t gap = capture_ns > first_capture_ns ? capture_ns - first_capture_ns : 0;
            return start_ns + std::llround(static_cast<double>(gap) / p.speed);
        }
        case Pacing::Mode::rate: return start_ns + std::llround(static_cast<double>(index) * 1e9 / p.frames_per_s);
    }
    return start_ns;
}

}  // namespace vdc::replay
