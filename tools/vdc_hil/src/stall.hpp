// vdc-hil --stall-module / --stall-master: freeze a process for a number of periods (SIGSTOP,
// then SIGCONT), as a long page fault, an SMI or a preempting higher-priority task would. The
// stopping thread runs at SCHED_FIFO above every program of the run while it does this, so the
// stall lasts what was asked and not what the scheduler makes of a SCHED_OTHER sleep.
#pragma once
#include <sys/types.h>

#include <cstdint>

namespace vdc::hil {

struct StallTiming {
    std::int64_t stopped_ns = 0;    // CLOCK_MONOTONIC when SIGSTOP was sent
    std::int64_t continued_ns = 0;  // when SIGCONT was sent
    bool fifo = false;              // the stopping thread got SCHED_FIFO (else the timing is looser)
};

// Stops `pid` for `duration_ns` and continues it; blocks for that long. SIGCONT is sent even if
// the sleep is interrupted.
StallTiming stall_process(pid_t pid, std::int64_t duration_ns);

// Above vdc-master's default priority (80) and the daemons' (70): the SIGCONT is not delayed
// by the programs it measures.
inline constexpr int kStallPriority = 90;

}  // namespace vdc::hil
