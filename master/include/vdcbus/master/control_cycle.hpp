// One control period of the master (seed Section IV-A, Steps 1-3, 5-7), real-time safe:
// no allocation, no locks, no file I/O; every wait ends at an absolute deadline.
#pragma once
#include <cstdint>

#include "vdcbus/master/master.hpp"

namespace vdc::master {

// Sleep until wake_ns (absolute CLOCK_MONOTONIC), run one cycle, push its CycleRecord to
// m.ring. A returned stop means the caller must stop the arm (the cycle sent no D).
CycleOutcome run_control_cycle(MasterRuntime& m, std::int64_t wake_ns) noexcept;

}  // namespace vdc::master
