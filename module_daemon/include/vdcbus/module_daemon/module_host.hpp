// ModuleHost: the real-time edge that serves one or more module nodes from ONE thread.
//
// Each hosted node is what a vdc-moduled process used to be: its own ModuleNode (state
// machine, watchdog, counters), its own joint hardware and its own transport (socket, MAC,
// and in the HIL its own network namespace). The host waits on all the transports at once
// (one WaitSet, epoll), hands every received frame to its node, sends the replies, and ticks
// every node at each wake-up, so each node's watchdog is served whatever the others do.
//
// Why one thread: on a machine with fewer cores than modules, N daemon processes each woken
// three times a period cost N context switches per phase; one thread woken once per phase by
// all N sockets costs one (docs/module-daemon.md, "Several nodes in one process"). On real
// hardware one node per host (one module computer per module) is the normal case and runs
// the same code.
//
// After start() nothing in run() allocates, frees or takes a lock; state changes go to each
// node's SpscRing, drained and logged by a non-RT thread. A spare that replaces a node
// (request_replace) is built and, once swapped out, deleted by the main thread; the RT thread
// only exchanges pointers (docs/module-daemon.md, "Replacing a module (hot-swap)").
#pragma once
#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "vdcbus/drivers/joint_hardware.hpp"
#include "vdcbus/drivers/transport.hpp"
#include "vdcbus/drivers/wait_set.hpp"
#include "vdcbus/module_daemon/module_node.hpp"
#include "vdcbus/module_daemon/node_recipe.hpp"
#include "vdcbus/rt/spsc_ring.hpp"

namespace vdc::moduled {

// One node and everything it owns. Built by the caller (vdc-moduled's main, or a test), then
// moved into the host. A replacement renews `descriptor_text` and `node` (the RT thread swaps
// them: read them from another thread only while run() is not running) and keeps the rest:
// the spare sits at the same place on the bus, on the same joint.
struct HostedNode {
    std::string name;                              // the module's name (logs, JSON)
    unsigned module = 0;                           // 1-based index K in the robot file
    std::string bus;                               // "eth:IFACE" or "can:IFACE" (logs, JSON)
    std::unique_ptr<const std::string> descriptor_text;  // NodeIdentity::descriptor_text points here
    std::unique_ptr<drv::JointHardware> joint;
    std::unique_ptr<drv::Transport> transport;
    std::unique_ptr<rt::SpscRing<TransitionRecord>> transitions;
    std::unique_ptr<ModuleNode> node;
    drv::Address master{};  // where spontaneous reports go: the group until a CONFIGURE names the master
    NodeRecipe recipe;      // what `node` was built from; its spares are built the same way
    // When the RT thread last found this node's socket empty: a frame read later arrived after
    // it, so it cannot have waited in our queue for longer (the kernel's stamp also counts time
    // the frame spent in the kernel's backlog before it reached the socket).
    std::int64_t queue_empty_ns = 0;
};

struct HostOptions {
    // After a wake-up that brought frames, keep polling every node's queue without sleeping
    // until this long has passed since the last frame (0 = always sleep). The next phase of the
    // same cycle (B after A, D after C) comes within a few hundred microseconds; polling for it
    // saves the wake-up, and a CPU kept busy does not halt, which on a VM is the largest single
    // cost (a halted vCPU can take hundreds of µs to run again).
    std::int64_t spin_ns = 0;
    // But poll for at most this fraction of the time that passes, whatever the number of
    // wake-ups (a budget that refills at this rate, up to this fraction of the shortest
    // configured period). The rest of the CPU is left to its SCHED_OTHER threads: where they
    // get less than 5 % of a second, the kernel stops every real-time thread on that CPU for up
    // to 50 ms to run them (the RT bandwidth limit, sched_rt_runtime_us; since Linux 6.12 the
    // fair deadline server). A cap per wake-up did not bound that: back-to-back wake-ups each
    // polled their share, and the soak saw a 50 ms stall of the host every few minutes.
    double spin_period_fraction = 0.6;
    // The longest single wait, so that a stop request is seen within it.
    std::int64_t max_wait_ns = 20'000'000;
    // Ethernet pads every frame to its 46-byte minimum payload; 0 sends frames as they are.
    std::size_t min_payload = 0;
};

// What the RT thread did, for the exit report.
struct HostCounters {
    std::uint64_t wakeups = 0;           // returns from the kernel wait
    std::uint64_t frames = 0;            // frames handed to nodes
    std::uint64_t spin_hits = 0;         // frames found while polling after a wake-up
    std::int64_t spin_ns = 0;            // time spent polling
    std::uint64_t spin_budget_spent = 0;  // polls cut short because the budget ran out
    // The thread's busy share (not asleep in the kernel wait) per second of wall time: the
    // largest, and the seconds above 0.9 (near the kernel's real-time bandwidth limit).
    double max_busy_share = 0.0;
    std::uint64_t busy_seconds_above_90 = 0;
    std::uint64_t send_errors = 0;       // replies a transport refused (also in its Counters)
    std::uint64_t wait_errors = 0;       // the wait itself failed (then the host sleeps 1 ms)
    std::uint64_t closed_nodes = 0;
    std::uint64_t replaced_nodes = 0;    // spares swapped in
    std::uint64_t swap_discarded = 0;    // frames queued for a node when its spare came in (not for the spare)
    std::uint64_t joint_wakeups = 0;     // a joint's own descriptor was readable (its poll(true) ran)
    std::uint64_t joint_wait_changes = 0;  // a joint's wait_fd() changed (a CAN drive once its period is known)
    std::uint64_t rt_allocations = 0;    // heap allocations by the RT loop (where the counter is linked)
    std::uint64_t rt_first_allocation_wakeup = 0;    // the wake-up that saw the first one (1 = the first)
    std::int64_t rt_first_allocation_after_ns = -1;  // ... this long after the loop started; -1: none
};

class ModuleHost {
public:
    // Registers every node's transport in one WaitSet. Throws TransportError when a transport
    // has no descriptor to wait on (the in-process loopback) or epoll refuses it.
    ModuleHost(std::vector<HostedNode> nodes, const HostOptions& options);
    ~ModuleHost();
    ModuleHost(const ModuleHost&) = delete;
    ModuleHost& operator=(const ModuleHost&) = delete;

    // The real-time loop, run by the caller's RT thread until `stop` is true; then every node
    // still open is stopped safely (torque off, brake on).
    void run(const std::atomic<bool>& stop) noexcept;

    // From any thread: node i stops answering as if its process had died, but safely (torque
    // off, brake on) and without touching the other nodes, until a spare is put in for it
    // (request_replace). The RT thread acts on it at its next wake-up (within max_wait_ns).
    void request_close(std::size_t i) noexcept;
    // From the main (non-RT) thread only: replace node i with a spare, as if the module at
    // that place in the chain had been swapped for a new one. Builds a fresh ModuleNode from
    // `descriptor` and node i's recipe (state boot, counters zero, joint untouched here) with
    // the serial spare_serial(recipe.serial, n) for the n-th replacement of node i, and hands
    // it to the RT thread, which at its next wake-up stops node i safely if it is still open
    // (torque off, brake on), swaps the spare in on the same joint and transport, makes the
    // joint safe again as a new node does, drops the frames queued for the old node and
    // serves the spare from then on (a closed node is opened again). Returns the spare's
    // serial. Throws std::out_of_range for a bad index, std::invalid_argument for a
    // descriptor a node cannot be built from, std::runtime_error while an earlier spare for
    // node i is still waiting for the RT thread.
    std::string request_replace(std::size_t i, const ModuleDescriptor& descriptor);
    // From the main thread: delete the nodes (and their descriptor texts) the RT thread has
    // swapped out. Returns how many. Call it now and then; a further spare for a node waits
    // until the previous old node has been collected (the RT thread never frees).
    std::size_t collect_replaced() noexcept;
    // Spares the RT thread has swapped in for node i (from any thread).
    std::uint32_t replacements(std::size_t i) const noexcept {
        return swapped_[i].load(std::memory_order_acquire);
    }
    // From any thread: the RT thread pushes a NodeDiagnostics snapshot of every open node.
    void request_diagnostics() noexcept { want_diagnostics_.store(true, std::memory_order_release); }

    std::size_t size() const noexcept { return nodes_.size(); }
    const HostedNode& node(std::size_t i) const noexcept { return nodes_[i]; }
    HostedNode& node(std::size_t i) noexcept { return nodes_[i]; }
    bool is_open(std::size_t i) const noexcept { return open_[i].load(std::memory_order_acquire) != 0; }
    // Snapshots pushed after request_diagnostics(); node index and snapshot.
    struct Snapshot {
        std::uint32_t node = 0;
        NodeDiagnostics diagnostics;
    };
    rt::SpscRing<Snapshot>& snapshots() noexcept { return snapshots_; }
    // Valid after run() returned.
    const HostCounters& counters() const noexcept { return c_; }

private:
    void serve(std::size_t i, std::int64_t& last_frame_ns) noexcept;
    void send(std::size_t i, std::size_t n, const drv::Address& sender) noexcept;
    void close_now(std::size_t i) noexcept;
    void swap_in(std::size_t i, NodeParts* spare) noexcept;
    std::int64_t next_deadline(std::int64_t now) const noexcept;
    std::int64_t spin_cap_ns() const noexcept;
    // The polling budget at `now` (refilled at spin_period_fraction since the last call).
    std::int64_t spin_budget(std::int64_t now) noexcept;
    void note_busy(std::int64_t woke, std::int64_t asleep) noexcept;
    void watch_joints() noexcept;

    std::vector<HostedNode> nodes_;
    HostOptions opt_;
    drv::WaitSet waits_;
    std::unique_ptr<std::atomic<std::uint8_t>[]> open_;
    std::unique_ptr<std::atomic<std::uint8_t>[]> close_requested_;
    std::atomic<bool> any_close_requested_{false};
    // Ownership of a spare passes main → pending_[i] → RT (swapped with node i's parts) →
    // retired_[i] (now holding the old node) → main, which deletes it. Each hand-over is one
    // atomic exchange: whoever gets the non-null pointer owns it.
    std::unique_ptr<std::atomic<NodeParts*>[]> pending_;
    std::unique_ptr<std::atomic<NodeParts*>[]> retired_;
    std::unique_ptr<std::atomic<std::uint32_t>[]> swapped_;
    std::atomic<bool> any_pending_{false};
    std::vector<unsigned> requested_;          // spares built per node (main thread only)
    std::vector<drv::Address> first_master_;   // a spare reports to the group until it is configured
    std::atomic<bool> want_diagnostics_{false};
    rt::SpscRing<Snapshot> snapshots_;
    std::vector<std::uint32_t> ready_;
    std::int64_t budget_ns_ = 0, budget_at_ns_ = 0;     // the polling budget and when it was refilled
    std::int64_t busy_window_start_ns_ = 0, busy_in_window_ns_ = 0;
    std::vector<int> joint_fd_;  // the joint descriptor watched per node (-1: none)
    std::vector<std::uint8_t> rx_;  // the largest max_payload() of the transports
    std::array<ReplyFrame, kMaxRepliesPerCall> out_{};
    HostCounters c_{};
};

}  // namespace vdc::moduled
