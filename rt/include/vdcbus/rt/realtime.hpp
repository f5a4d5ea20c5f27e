// Real-time set-up of a process and its threads: memory locking, SCHED_FIFO, CPU affinity,
// absolute sleeps. Each call that the system may refuse returns a message saying why and
// what to do, so the caller can warn and run on (ros2_control's habit).
#pragma once
#include <cstdint>
#include <string>

#include "vdcbus/rt/clock.hpp"

namespace vdc::rt {

struct RealtimeSettings {
    bool lock_memory = true;  // mlockall(MCL_CURRENT | MCL_FUTURE)
    int priority = 80;        // SCHED_FIFO priority 1..99; 0 = stay SCHED_OTHER
    int cpu = -1;             // pin the calling thread to this CPU; -1 = no affinity
    std::size_t prefault_stack_bytes = 256 * 1024;  // touch this much stack so it is resident
};

struct RealtimeReport {
    bool memory_locked = false;
    bool fifo = false;
    bool pinned = false;
    std::string warnings;  // empty if everything was granted; one line per refusal
};

// Apply to the calling thread (and, for memory locking, the process). Never throws.
RealtimeReport apply_realtime(const RealtimeSettings& s);

}  // namespace vdc::rt
