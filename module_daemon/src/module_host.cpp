#include "vdcbus/module_daemon/module_host.hpp"

#include <algorithm>
#include <limits>

#include "vdcbus/rt/allocation_guard.hpp"
#include "vdcbus/rt/realtime.hpp"

namespace vdc::moduled {

ModuleHost::ModuleHost(std::vector<HostedNode> nodes, const HostOptions& options)
    : nodes_(std::move(nodes)),
      opt_(options),
      waits_(nodes_.size()),
      open_(std::make_unique<std::atomic<std::uint8_t>[]>(nodes_.size())),
      close_requested_(std::make_unique<std::atomic<std::uint8_t>[]>(nodes_.size())),
      snapshots_(std::max<std::size_t>(4 * nodes_.size(), 4)),
      ready_(std::max<std::size_t>(nodes_.size(), 1)) {
    std::size_t largest = 0;
    for (std::size_t i = 0; i < nodes_.size(); ++i) {
        HostedNode& h = nodes_[i];
        const int fd = h.transport->wait_fd();
        if (fd < 0)
            throw drv::TransportError(drv::TransportError::Kind::invalid_config, EINVAL,
                                      "module " + h.name + ": its transport has no descriptor to wait on; a "
                                      "ModuleHost serves kernel-backed transports (raw Ethernet, SocketCAN)");
        waits_.add(fd, static_cast<std::uint32_t>(i));
        open_[i].store(1, std::memory_order_relaxed);
        close_requested_[i].store(0, std::memory_order_relaxed);
        largest = std::max(largest, h.transport->max_payload());
    }
    rx_.assign(largest, 0);
}

ModuleHost::~ModuleHost() = default;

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
    const drv::MacAddress own = h.transport->local_address().mac;
    for (;;) {
        drv::Received r;
        const drv::Status st = h.transport->try_receive(rx_, r);
        if (st == drv::Status::truncated) continue;  // counted by the transport; no vdc message is that long
        if (st != drv::Status::ok) return;           // nothing queued (or an error the counters show)
        const std::int64_t now = rt::now_ns();
        last_frame_ns = now;
        ++c_.frames;
        const bool unicast = r.destination.mac == own;
        const bool from_master = h.node->session() != 0 && r.source.mac == h.master.mac;
        const HandleResult res = h.node->handle({rx_.data(), r.length}, now, unicast, out_, from_master);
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

std::int64_t ModuleHost::spin_cap_ns() const noexcept {
    std::int64_t shortest = 0;  // 0 until a node is configured: no spinning before there are cycles
    for (std::size_t i = 0; i < nodes_.size(); ++i) {
        const std::int64_t p = nodes_[i].node->period_ns();
        if (open_[i].load(std::memory_order_relaxed) && p > 0 && (shortest == 0 || p < shortest)) shortest = p;
    }
    return static_cast<std::int64_t>(opt_.spin_period_fraction * static_cast<double>(shortest));
}

std::int64_t ModuleHost::next_deadline(std::int64_t now) const noexcept {
    std::int64_t d = now + opt_.max_wait_ns;
    for (std::size_t i = 0; i < nodes_.size(); ++i)
        if (open_[i].load(std::memory_order_relaxed)) d = std::min(d, nodes_[i].node->next_deadline_ns());
    return d;
}

void ModuleHost::run(const std::atomic<bool>& stop) noexcept {
    const rt::AllocationGuard guard;
    const std::size_t n = nodes_.size();
    while (!stop.load(std::memory_order_relaxed)) {
        const int ready = waits_.wait(next_deadline(rt::now_ns()), ready_);
        ++c_.wakeups;
        const std::int64_t woke = rt::now_ns();
        std::int64_t last_frame = 0;
        if (ready < 0) {
            ++c_.wait_errors;
            rt::sleep_until_ns(rt::now_ns() + 1'000'000);  // do not spin on a broken wait
        }
        for (int r = 0; r < ready; ++r) {
            const std::size_t i = ready_[static_cast<std::size_t>(r)];
            if (open_[i].load(std::memory_order_relaxed)) serve(i, last_frame);
        }
        // Poll for the next phase of the cycle instead of sleeping (HostOptions::spin_ns).
        const std::int64_t spin_until = woke + (opt_.spin_ns > 0 ? spin_cap_ns() : 0);
        while (opt_.spin_ns > 0 && last_frame != 0 && rt::now_ns() - last_frame < opt_.spin_ns &&
               rt::now_ns() < spin_until && !stop.load(std::memory_order_relaxed)) {
            const std::uint64_t before = c_.frames;
            for (std::size_t i = 0; i < n; ++i)
                if (open_[i].load(std::memory_order_relaxed)) serve(i, last_frame);
            c_.spin_hits += c_.frames - before;
#if defined(__x86_64__) || defined(__i386__)
            __builtin_ia32_pause();
#endif
        }
        // Every node's time-driven checks (watchdog, joint faults), whichever socket woke us.
        const std::int64_t now = rt::now_ns();
        for (std::size_t i = 0; i < n; ++i) {
            if (!open_[i].load(std::memory_order_relaxed)) continue;
            send(i, nodes_[i].node->tick(now, out_), nodes_[i].master);
        }
        if (any_close_requested_.exchange(false, std::memory_order_acq_rel))
            for (std::size_t i = 0; i < n; ++i)
                if (close_requested_[i].exchange(0, std::memory_order_acq_rel)) close_now(i);
        if (want_diagnostics_.exchange(false, std::memory_order_acq_rel))
            for (std::size_t i = 0; i < n; ++i)
                if (open_[i].load(std::memory_order_relaxed))
                    snapshots_.push(Snapshot{static_cast<std::uint32_t>(i), nodes_[i].node->diagnostics()});
    }
    for (std::size_t i = 0; i < n; ++i)
        if (open_[i].load(std::memory_order_relaxed)) nodes_[i].node->safe_stop();
    c_.rt_allocations = guard.allocations();
}

}  // namespace vdc::moduled
