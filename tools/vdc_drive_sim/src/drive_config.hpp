// What a simulated drive is: its node id, its scaling (the same relation between drive units
// and the joint as the host's, docs/canopen.md), identity, limits and the fault behaviour.
#pragma once
#include <cstdint>

#include "vdcbus/canopen/si_scaling.hpp"

namespace vdc::drive_sim {

struct DriveConfig {
    std::uint8_t node = 1;
    // counts per motor revolution, gear ratio, mounting (direction, offset), rated torque (N·m).
    canopen::Cia402Scaling scaling{131072, 100, 0.0, 1, 1.27};
    std::uint16_t max_torque = 3000;      // 0x6072, per mille of rated torque
    std::uint16_t heartbeat_ms = 100;     // 0x1017 after a reset
    std::int64_t sync_timeout_ns = 0;     // no SYNC for this long while operation enabled: fault (0 = off)
    unsigned over_torque_cycles = 10;     // SYNCs in a row with the target beyond 0x6072: fault (0 = never)
    std::uint32_t vendor_id = 0x00000000;   // 0x1018:01 (none assigned: a simulator)
    std::uint32_t product_code = 0x00000402;
    std::uint32_t revision = 0x00010000;
    std::uint32_t serial = 1;
};

}  // namespace vdc::drive_sim
