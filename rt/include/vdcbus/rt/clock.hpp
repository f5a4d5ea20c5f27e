// The project's one clock: CLOCK_MONOTONIC in nanoseconds. Deadlines, time stamps and
// durations everywhere (master, modules, transports, tools) are read from it, so values from
// different places compare directly.
#pragma once
#include <cstdint>

namespace vdc::rt {

// CLOCK_MONOTONIC in ns.
std::int64_t now_ns() noexcept;
// clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME) to an absolute time, EINTR retried.
void sleep_until_ns(std::int64_t deadline_ns) noexcept;

}  // namespace vdc::rt
