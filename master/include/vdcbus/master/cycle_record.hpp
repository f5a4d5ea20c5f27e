// What the real-time thread hands the logger once per cycle through rt::SpscRing: fixed size,
// trivially copyable (no pointers, no strings).
#pragma once
#include <array>
#include <cstdint>
#include <type_traits>

#include "vdcbus/master/limits.hpp"

namespace vdc::master {

struct CycleRecord {
    std::uint64_t cycle = 0;  // 0 = the first control cycle
    double t_s = 0.0;         // trajectory time of this cycle
    std::uint32_t n = 0;      // modules
    std::array<double, kMaxModules> q{};    // measured (or held) joint positions
    std::array<double, kMaxModules> q_d{};  // desired joint positions
    std::array<double, kMaxModules> tau{};  // D values sent (vdc) or commanded torques (ctc, pid)
    double comm_us = 0.0;            // A request sent → last D sent
    double phase_a_us = 0.0;         // A request sent → A replies complete or deadline
    double phase_bc_us = 0.0;        // first B sent → C replies complete or deadline (vdc only)
    double wakeup_latency_us = 0.0;  // actual wake-up − programmed wake-up
    std::uint8_t missed = 0;         // 1: the cycle ended after the next programmed wake-up
    std::uint8_t held = 0;           // 1: the arm was held (A only; q_d = q, no torque)
    std::uint64_t lost_a_mask = 0;   // bit k: module k+1 gave no A reply in time this cycle
    std::uint64_t lost_c_mask = 0;   // bit k: module k+1 gave no C reply in time this cycle
    std::uint32_t late_replies = 0;  // replies of an earlier cycle (or phase) that arrived in this one (discarded)
    std::array<std::uint8_t, kMaxModules> late{};  // the same, per module (saturating at 255)
    std::uint32_t rejected_frames = 0;  // frames that failed to decode or came from a wrong sender
    // For the live status (docs/master.md, "Live status"): each position's SlotState as the
    // previous cycle left it, and the fault this cycle ended on (module index, its bits).
    std::array<std::uint8_t, kMaxModules> slot_state{};
    std::int32_t fault_module = -1;
    std::uint32_t fault_bits = 0;
};
static_assert(std::is_trivially_copyable_v<CycleRecord>);

}  // namespace vdc::master
