// One control period of the master (seed Section IV-A, Steps 1-3, 5-7) as the three moments
// MasterNode reacts to. Each returns at once: the node's edge owns waiting and sending.
//
//   begin_cycle   at the wake-up          Step 1: the A request
//   accept_reply  per received reply      A and C replies of this cycle, fault reports
//   close_a       all A in, or deadline   hold/lost check, Step 2, Step 3: B (vdc);
//                                         the baseline law and D (ctc, pid)
//   close_c       all C in, or deadline   hold/lost check, Step 6, Step 7: D
//
// Real-time safe: no allocation, no locks, no I/O, no clock (times are passed in).
#pragma once
#include <cstdint>
#include <span>

#include "vdcbus/master/master.hpp"
#include "vdcbus/master/tx_queue.hpp"
#include "vdcbus/protocol/message.hpp"

namespace vdc::master {

// Start the period programmed for m.wake_ns (now_ns: the actual wake-up): A request to all.
void begin_cycle(MasterRuntime& m, std::int64_t now_ns, TxQueue& tx) noexcept;

// Sort one checked message into this cycle. Returns true when it completed the exchange the
// cycle is collecting (every module answered): the caller closes that exchange at once.
bool accept_reply(MasterRuntime& m, const proto::MessageView& v, const drv::Address& source) noexcept;

// Close the A exchange (every reply in, or its deadline). The outcome's stop is set when a
// module is lost or faulted; the cycle then ends without B or D.
CycleOutcome close_a(MasterRuntime& m, std::int64_t now_ns, TxQueue& tx) noexcept;

// Close the C exchange, then Step 6 and D. Ends the cycle.
CycleOutcome close_c(MasterRuntime& m, std::int64_t now_ns, TxQueue& tx) noexcept;

// When the current exchange must close (its deadline), or the next wake-up when idle.
std::int64_t cycle_deadline(const MasterRuntime& m) noexcept;

}  // namespace vdc::master
