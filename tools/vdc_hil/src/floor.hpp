// The floor of the HIL bus: what the OS and the bridge alone cost for one control cycle's
// message pattern, with no control work (no codec, no law, no arm), so a HIL report can state
// its communication time as a ratio to the floor measured on the same machine in the same run.
//
// The master side is one SCHED_FIFO thread in the master's namespace, waking on absolute
// period boundaries as vdc-master does; the module side is ONE SCHED_FIFO thread serving every
// module's socket (each opened in its module's namespace) through one WaitSet, the shape of
// the module host. Frames have the real compact16 sizes; their content is a small tag only.
#pragma once
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "vdcbus/drivers/transport.hpp"
#include "vdcbus/protocol/config.hpp"

namespace vdc::hil {

// Payload bytes (after the 14-byte Ethernet header) of each frame kind of one cycle.
struct FloorPayloads {
    std::size_t a_request = 0, a_reply = 0, b = 0, c_reply = 0, d = 0;
};

// The real compact16 messages for `modules` modules (the protocol's encoders), sized as they
// go over the HIL bus: vdc-master sends its requests at message length (veth pads nothing),
// the module side pads its replies to the 46-byte Ethernet minimum. B and D are one frame
// each up to vdc-master's 32 modules. Throws std::runtime_error for 0 or more than 32 modules.
FloorPayloads compact16_payloads(std::size_t modules);

struct FloorOptions {
    std::string master_netns;               // namespace of the master's interface
    std::vector<std::string> module_netns;  // one per module, address order (1..n)
    std::string interface = "vdcbus0";      // the bus interface's name in every namespace
    std::uint16_t ethertype = proto::ProtocolConfig{}.ethertype;
    drv::MacAddress group = proto::ProtocolConfig{}.group_mac;
    double rate_hz = 1000.0;
    std::size_t cycles = 2000;        // measured cycles of EACH pattern: 2 × cycles periods
    std::size_t warmup_cycles = 20;   // of each pattern, before those, not counted
    int master_priority = 80, module_priority = 70;  // SCHED_FIFO, as vdc-hil runs them
    int master_cpu = 1, module_cpu = 0;              // -1: no pinning
    std::size_t rx_ring_frames = 64;  // module side (vdc-hil's daemons); the master uses recvmsg
    // Module side: poll every socket this long after a burst before sleeping again, as the
    // module host does (vdc-moduled --spin-us), so the floor is that of the same wait strategy.
    std::int64_t module_spin_ns = 0;
    std::optional<FloorPayloads> payload;  // nullopt: compact16_payloads(module_netns.size())
    // Set (to a signal number) by the caller's handler: the run ends after the current cycle
    // and returns what it measured (cycles < requested).
    const std::atomic<int>* interrupt = nullptr;
};

struct FloorStats {
    double p50_us = 0, p99_us = 0, max_us = 0;  // nearest rank, as vdc-master's comm_us
    std::uint64_t cycles = 0;                   // measured cycles of this pattern
    std::uint64_t lost_replies = 0;             // replies not in by their deadline
};

struct FloorResult {
    // 1 group A request, n replies: the send → the last reply (or the A deadline).
    FloorStats one_to_n;
    // A → n A replies → B → n C replies → D, timed as vdc-master's comm_us.
    FloorStats four_exchanges;
    FloorPayloads payload;           // the sizes used
    std::uint64_t send_errors = 0;   // sends a transport refused, both sides
    std::string realtime_warnings;   // what the system refused (rt::apply_realtime), one per line
};

// Runs the two patterns interleaved cycle by cycle (so machine noise hits both alike) on the
// namespaces of an existing bus (Topology). Throws std::runtime_error with a message naming the
// namespace or option at fault; a refused SCHED_FIFO or pinning is a warning, not an error.
FloorResult measure_floor(const FloorOptions& options);

}  // namespace vdc::hil
