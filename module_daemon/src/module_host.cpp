#include "vdcbus/module_daemon/module_host.hpp"

#include <algorithm>
#include <limits>
#include <stdexcept>

#include "vdcbus/rt/allocation_guard.hpp"
#include "vdcbus/rt/realtime.hpp"

namespace vdc::moduled {

// The RT thread's side of a replacement is an exchange of these: it must never fall back to a lock.
static_assert(std::atomic<NodeParts*>::is_always_lock_free);
static_assert(std::atomic<std::uint32_t>::is_always_lock_free);

ModuleHost::ModuleHost(std::vector<HostedNode> nodes, const HostOptions& options)
    : nodes_(std::move(nodes)),
      opt_(options),
      waits_(2 * nodes_.size()),
      open_(std::make_unique<std::atomic<std::uint8_t>[]>(nodes_.size())),
      close_requested_(std::make_unique<std::atomic<std::uint8_t>[]>(nodes_.size())),
      pending_(std::make_unique<std::atomic<NodeParts*>[]>(nodes_.size())),
      retired_(std::make_unique<std::atomic<NodeParts*>[]>(nodes_.size())),
      swapped_(std::make_unique<std::atomic<std::uint32_t>[]>(nodes_.size())),
      requested_(nodes_.size(), 0),
      snapshots_(std::max<std::size_t>(4 * nodes_.size(), 4)),
      ready_(std::max<std::size_t>(2 * nodes_.size(), 1)) {
    std::size_t largest = 0;
    for (std::size_t i = 0; i < nodes_.size(); ++i) {
        HostedNode& h = nodes_[i];
        const int fd = h.transport->wait_fd();
        if (fd < 0)
            throw drv::TransportError(drv::TransportError::Kind::invalid_config, EINVAL,
                                      "module " + h.name + ": its transport has no descriptor to wait on; a "
                                      "ModuleHost serves kernel-backed transports (raw Ethernet, SocketCAN)");
        waits_.add(fd, static_cast<std::uint32_t>(i));
        // A joint with a descriptor of its own (a CAN drive) is watched too, tagged n + i: its
        // frames are taken when they come, before the node's sockets are served.
        joint_fd_.push_back(h.joint ? h.joint->wait_fd() : -1);
        if (joint_fd_.back() >= 0) waits_.add(joint_fd_.back(), static_cast<std::uint32_t>(nodes_.size() + i));
        open_[i].store(1, std::memory_order_relaxed);
        close_requested_[i].store(0, std::memory_order_relaxed);
        pending_[i].store(nullptr, std::memory_order_relaxed);
        retired_[i].store(nullptr, std::memory_order_relaxed);
        swapped_[i].store(0, std::memory_order_relaxed);
        first_master_.push_back(h.master);
        largest = std::max(largest, h.transport->max_payload());
    }
    rx_.assign(largest, 0);
}

ModuleHost::~ModuleHost() {
    for (std::size_t i = 0; i < nodes_.size(); ++i) {
        delete pending_[i].exchange(nullptr, std::memory_order_acq_rel);
        delete retired_[i].exchange(nullptr, std::memory_order_acq_rel);
    }
}

std::string ModuleHost::request_replace(std::size_t i, const ModuleDescriptor& descriptor) {
    if (i >= nodes_.size())
        throw std::out_of_range("request_replace: node " + std::to_string(i) + " of " +
                                std::to_string(nodes_.size()));
    collect_replaced();
    HostedNode& h = nodes_[i];
    if (pending_[i].load(std::memory_order_acquire) != nullptr)
        throw std::runtime_error(h.name + ": the previous spare has not been swapped in yet");
    const std::string serial = spare_serial(h.recipe.serial, requested_[i] + 1);
    // Built here, where allocating is fine; the joint stays as the RT thread drives it.
    auto spare = std::make_unique<NodeParts>(
        build_node(descriptor, h.recipe, serial, *h.joint, h.transitions.get(), JointAtStart::untouched));
    ++requested_[i];
    pending_[i].store(spare.release(), std::memory_order_release);
    any_pending_.store(true, std::memory_order_release);
    return serial;
}

std::size_t ModuleHost::collect_replaced() noexcept {
    std::size_t n = 0;
    for (std::size_t i = 0; i < nodes_.size(); ++i)
        if (NodeParts* old = retired_[i].exchange(nullptr, std::memory_order_acq_rel)) {
            delete old;  // ModuleNode's destructor does not touch the joint
            ++n;
        }
    return n;
}

void ModuleHost::request_close(std::size_t i) noexcept {
    if (i >= nodes_.size()) return;
    close_requested_[i].store(1, std::memory_order_release);
    any_close_requested_.store(true, std::memory_order_release);
}

void ModuleHost::send(std::size_t i, std::size_t n, const drv::Address& sender) noexcept {
    HostedNode& h = nodes_[i];
    for (std::size_t r = 0; r < n; ++r) {
        ReplyFrame& f = out_[r];
        // Pad to the bus's minimum payload with zeros (docs/protocol.md §2).
        const std::size_t len = std::max(f.length, opt_.min_payload);
        std::fill(f.bytes.begin() + static_cast<std::ptrdiff_t>(f.length),
                  f.bytes.begin() + static_cast<std::ptrdiff_t>(len), std::uint8_t{0});
        if (h.transport->send(f.to_sender ? sender : h.master, {f.bytes.data(), len}) != drv::Status::ok)
            ++c_.send_errors;
    }
}

// Every frame queued for node i: handle it, send its replies.
void ModuleHost::serve(std::size_t i, std::int64_t& last_frame_ns) noexcept {
    HostedNode& h = nodes_[i];
    const drv::Address own = h.transport->local_address();  // its MAC, or its CAN node id
    for (;;) {
        drv::Received r;
        const drv::Status st = h.transport->try_receive(rx_, r);
        if (st == drv::Status::truncated) continue;  // counted by the transport; no vdc message is that long
        if (st != drv::Status::ok) {                 // nothing queued (or an error the counters show)
            h.queue_empty_ns = rt::now_ns();
            // Nothing behind a late D: it is the newest torque, applied now.
            send(i, h.node->queue_drained(h.queue_empty_ns, out_), h.master);
            return;
        }
        const std::int64_t now = rt::now_ns();
        last_frame_ns = now;
        ++c_.frames;
        const bool unicast = r.destination == own;
        const bool from_master = h.node->session() != 0 && r.source == h.master;
        // How long the frame waited for us: from the kernel's arrival stamp, but never from before
        // we last found the queue empty (time in the kernel's backlog is not our stall). A D that
        // waited behind a stall of this thread for more than a period is applied only if nothing
        // is queued behind it (queue_drained above).
        const std::int64_t arrived = std::max(r.kernel_monotonic_ns, h.queue_empty_ns);
        const HandleResult res = h.node->handle({rx_.data(), r.length}, now, unicast, out_, from_master,
                                                drv::station_bytes(r.source).span(), arrived);
        if (res.accepted_configure) h.master = r.source;
        send(i, res.replies, r.source);
    }
}

void ModuleHost::close_now(std::size_t i) noexcept {
    if (open_[i].load(std::memory_order_relaxed) == 0) return;
    waits_.remove(nodes_[i].transport->wait_fd());
    nodes_[i].node->safe_stop();
    open_[i].store(0, std::memory_order_release);
    ++c_.closed_nodes;
}

// RT thread. No allocation, no free: unique_ptr swaps and atomic stores only.
void ModuleHost::swap_in(std::size_t i, NodeParts* spare) noexcept {
    HostedNode& h = nodes_[i];
    const State was = h.node->state();
    const bool was_open = open_[i].load(std::memory_order_relaxed) != 0;
    if (!was_open) {
        try {
            waits_.add(h.transport->wait_fd(), static_cast<std::uint32_t>(i));  // a closed node left the set
        } catch (...) {
            // Not expected for a descriptor that was watched before (the set has room for it).
            // The slot stays as it was, closed; the spare goes back to the main thread unused.
            retired_[i].store(spare, std::memory_order_release);
            return;
        }
    }
    if (was_open) h.node->safe_stop();  // the module taken out: torque off, brake on
    std::swap(h.node, spare->node);
    std::swap(h.descriptor_text, spare->descriptor_text);  // the old text lives on with the old node
    h.node->safe_stop();  // the spare's power-on state, set by the thread that owns the joint
    h.master = first_master_[i];
    // Whatever is queued was sent to the module taken out (or to the empty slot), not to the spare.
    for (int k = 0; k < 4096; ++k) {
        drv::Received r;
        const drv::Status st = h.transport->try_receive(rx_, r);
        if (st != drv::Status::ok && st != drv::Status::truncated) break;
        ++c_.swap_discarded;
    }
    open_[i].store(1, std::memory_order_release);
    if (h.transitions) {
        TransitionRecord r;
        r.t_ns = rt::now_ns();
        r.from = was;
        r.to = h.node->state();
        r.kind = RecordKind::replaced;
        r.serial = h.node->identity().serial;
        h.transitions->push(r);
    }
    retired_[i].store(spare, std::memory_order_release);
    swapped_[i].fetch_add(1, std::memory_order_acq_rel);
    ++c_.replaced_nodes;
}

// A joint's descriptor may change with its configuration (a CAN drive drains its socket on
// its own schedule once it knows the period, and asks for no wake-ups per frame then): follow
// it. One virtual call per node per wake-up; epoll_ctl only on a change.
void ModuleHost::watch_joints() noexcept {
    for (std::size_t i = 0; i < nodes_.size(); ++i) {
        if (!nodes_[i].joint) continue;
        const int fd = nodes_[i].joint->wait_fd();
        if (fd == joint_fd_[i]) continue;
        if (joint_fd_[i] >= 0) waits_.remove(joint_fd_[i]);
        joint_fd_[i] = -1;
        ++c_.joint_wait_changes;
        if (fd < 0) continue;
        try {
            waits_.add(fd, static_cast<std::uint32_t>(nodes_.size() + i));
            joint_fd_[i] = fd;
        } catch (...) {
            ++c_.wait_errors;  // not expected (the set has room for every joint); its poll(false) still runs
        }
    }
}

std::int64_t ModuleHost::spin_cap_ns() const noexcept {
    std::int64_t shortest = 0;  // 0 until a node is configured: no spinning before there are cycles
    for (std::size_t i = 0; i < nodes_.size(); ++i) {
        const std::int64_t p = nodes_[i].node->period_ns();
        if (open_[i].load(std::memory_order_relaxed) && p > 0 && (shortest == 0 || p < shortest)) shortest = p;
    }
    return static_cast<std::int64_t>(opt_.spin_period_fraction * static_cast<double>(shortest));
}

std::int64_t ModuleHost::spin_budget(std::int64_t now) noexcept {
    const std::int64_t cap = spin_cap_ns();
    if (budget_at_ns_ != 0 && now > budget_at_ns_)
        budget_ns_ += static_cast<std::int64_t>(opt_.spin_period_fraction * static_cast<double>(now - budget_at_ns_));
    budget_at_ns_ = now;
    budget_ns_ = std::min(budget_ns_, cap);
    return budget_ns_;
}

void ModuleHost::note_busy(std::int64_t woke, std::int64_t asleep) noexcept {
    if (busy_window_start_ns_ == 0) busy_window_start_ns_ = woke;
    busy_in_window_ns_ += asleep - woke;
    const std::int64_t window = asleep - busy_window_start_ns_;
    if (window < 1'000'000'000) return;
    const double share = static_cast<double>(busy_in_window_ns_) / static_cast<double>(window);
    c_.max_busy_share = std::max(c_.max_busy_share, share);
    if (share > 0.9) ++c_.busy_seconds_above_90;
    busy_window_start_ns_ = asleep;
    busy_in_window_ns_ = 0;
}

std::int64_t ModuleHost::next_deadline(std::int64_t now) const noexcept {
    std::int64_t d = now + opt_.max_wait_ns;
    for (std::size_t i = 0; i < nodes_.size(); ++i)
        if (open_[i].load(std::memory_order_relaxed)) d = std::min(d, nodes_[i].node->next_deadline_ns());
    return d;
}

void ModuleHost::run(const std::atomic<bool>& stop) noexcept {
    rt::AllocationWatch allocs(rt::now_ns());
    const std::size_t n = nodes_.size();
    std::int64_t woke = 0;
    while (!stop.load(std::memory_order_relaxed)) {
        const std::int64_t asleep = rt::now_ns();
        if (woke != 0) note_busy(woke, asleep);
        const int ready = waits_.wait(next_deadline(asleep), ready_);
        ++c_.wakeups;
        woke = rt::now_ns();
        std::int64_t last_frame = 0;
        if (ready < 0) {
            ++c_.wait_errors;
            rt::sleep_until_ns(rt::now_ns() + 1'000'000);  // do not spin on a broken wait
        }
        for (int r = 0; r < ready; ++r) {  // the joints first: a reply then carries what they brought
            const std::size_t t = ready_[static_cast<std::size_t>(r)];
            if (t >= n) {
                nodes_[t - n].joint->poll(true);
                ++c_.joint_wakeups;
            }
        }
        for (int r = 0; r < ready; ++r) {
            const std::size_t i = ready_[static_cast<std::size_t>(r)];
            if (i < n && open_[i].load(std::memory_order_relaxed)) serve(i, last_frame);
        }
        // Poll for the next phase of the cycle instead of sleeping (HostOptions::spin_ns), within
        // the polling budget (HostOptions::spin_period_fraction).
        if (opt_.spin_ns > 0 && last_frame != 0) {
            const std::int64_t spin_start = rt::now_ns();
            const std::int64_t spin_until = spin_start + spin_budget(spin_start);
            std::int64_t t = spin_start;
            while (t - last_frame < opt_.spin_ns && t < spin_until && !stop.load(std::memory_order_relaxed)) {
                const std::uint64_t before = c_.frames;
                for (std::size_t i = 0; i < n; ++i)
                    if (open_[i].load(std::memory_order_relaxed)) serve(i, last_frame);
                c_.spin_hits += c_.frames - before;
#if defined(__x86_64__) || defined(__i386__)
                __builtin_ia32_pause();
#endif
                t = rt::now_ns();
            }
            if (t >= spin_until && t - last_frame < opt_.spin_ns) ++c_.spin_budget_spent;
            budget_ns_ = std::max<std::int64_t>(0, budget_ns_ - (t - spin_start));
            c_.spin_ns += t - spin_start;
        }
        // Every node's time-driven checks (watchdog, joint faults), whichever socket woke us.
        const std::int64_t now = rt::now_ns();
        for (std::size_t i = 0; i < n; ++i) {
            if (!open_[i].load(std::memory_order_relaxed)) continue;
            send(i, nodes_[i].node->tick(now, out_), nodes_[i].master);
        }
        watch_joints();
        if (any_close_requested_.exchange(false, std::memory_order_acq_rel))
            for (std::size_t i = 0; i < n; ++i)
                if (close_requested_[i].exchange(0, std::memory_order_acq_rel)) close_now(i);
        if (any_pending_.exchange(false, std::memory_order_acq_rel))
            for (std::size_t i = 0; i < n; ++i) {
                if (pending_[i].load(std::memory_order_acquire) == nullptr) continue;
                // The last old node of this slot is not collected yet: the slot for it is
                // taken, and the RT thread frees nothing. Try again at the next wake-up.
                if (retired_[i].load(std::memory_order_acquire) != nullptr) {
                    any_pending_.store(true, std::memory_order_release);
                    continue;
                }
                if (NodeParts* spare = pending_[i].exchange(nullptr, std::memory_order_acq_rel)) swap_in(i, spare);
            }
        if (want_diagnostics_.exchange(false, std::memory_order_acq_rel))
            for (std::size_t i = 0; i < n; ++i)
                if (open_[i].load(std::memory_order_relaxed))
                    snapshots_.push(Snapshot{static_cast<std::uint32_t>(i), nodes_[i].node->diagnostics()});
        allocs.check(c_.wakeups);
    }
    for (std::size_t i = 0; i < n; ++i)
        if (open_[i].load(std::memory_order_relaxed)) nodes_[i].node->safe_stop();
    allocs.check(c_.wakeups);
    c_.rt_allocations = allocs.allocations();
    c_.rt_first_allocation_wakeup = allocs.seen() ? allocs.first_pass() : 0;
    c_.rt_first_allocation_after_ns = allocs.seen() ? allocs.first_after_ns() : -1;
}

}  // namespace vdc::moduled
