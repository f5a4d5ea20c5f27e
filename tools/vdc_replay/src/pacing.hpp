// When vdc-replay sends each frame: back to back, at the capture's own spacing (optionally
// sped up or slowed down), or at a fixed number of frames per second. Deadlines are absolute
// (the start plus an offset), so a late frame does not push back the ones after it. Pure.
#pragma once
#include <cstdint>

namespace vdc::replay {

struct Pacing {
    enum class Mode { fast, timed, rate };
    Mode mode = Mode::fast;
    double speed = 1.0;           // timed: capture gaps are divided by this
    double frames_per_s = 0.0;    // rate
};

// The monotonic time (ns) at which frame `index` (0-based, counting sent frames only) is due,
// `capture_ns` its capture time stamp; `start_ns` the time the first one was sent,
// `first_capture_ns` its capture time stamp. Fast: `start_ns` (now, always due).
// A capture time stamp before the first one (a capture out of order) counts as the first's.
std::int64_t due_ns(const Pacing& p, std::int64_t start_ns, std::int64_t first_capture_ns, std::int64_t capture_ns,
                    std::uint64_t index);

}  // namespace vdc::replay
