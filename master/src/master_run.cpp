// The loop of vdc-master: wait until the node's deadline or a frame, hand either to the node,
// send what it returns. One control cycle through it: docs/master.md, "One cycle".
#include "vdcbus/master/master_run.hpp"

#include <atomic>
#include <chrono>
#include <memory>
#include <optional>
#include <thread>

#include <spdlog/spdlog.h>

#include "vdcbus/rt/allocation_guard.hpp"
#include "vdcbus/rt/clock.hpp"
#include "vdcbus/rt/realtime.hpp"
#include "vdcbus/master/status_server.hpp"
#include "vdcbus/master/stream_check.hpp"
#include "vdcbus/master/stream_feed.hpp"
#include "vdcbus/support/json_output.hpp"

namespace vdc::master {
namespace {

// The live status' percentiles: over the last 10 s at 1 kHz (a window, so a query costs the same
// in the first minute and the tenth hour).
constexpr std::size_t kLiveWindowCycles = 10000;

// The node's messages are printed by this thread, never by the real-time one: spdlog formats
// and writes (it may allocate and block), the node only pushes fixed-size texts to its ring.
class MessagePrinter {
public:
    explicit MessagePrinter(MasterNode& node) : node_(node), thread_([this] { run(); }) {}
    ~MessagePrinter() { finish(); }
    MessagePrinter(const MessagePrinter&) = delete;
    MessagePrinter& operator=(const MessagePrinter&) = delete;
    // Stops the thread and prints what is left (then the caller's own lines come after them).
    void finish() {
        if (thread_.joinable()) {
            stop_.store(true, std::memory_order_relaxed);
            thread_.join();
        }
        drain();
        if (const std::uint64_t lost = node_.messages_dropped(); lost != reported_lost_) {
            spdlog::warn("{} message(s) of the master were dropped: its message ring was full", lost - reported_lost_);
            reported_lost_ = lost;
        }
    }

private:
    void run() {
        while (!stop_.load(std::memory_order_relaxed)) {
            drain();
            std::this_thread::sleep_for(std::chrono::milliseconds(5));
        }
    }
    void drain() {
        MasterMessage m;
        while (node_.pop_message(m)) spdlog::info("{}", m.view());
    }
    MasterNode& node_;
    std::atomic<bool> stop_{false};
    std::uint64_t reported_lost_ = 0;
    std::thread thread_;
};

// mlockall, SCHED_FIFO, affinity for the calling thread; each refusal is printed and the
// master runs on with what it got.
void apply_realtime(const MasterOptions& o) {
    rt::RealtimeSettings s;
    s.lock_memory = o.lock_memory;
    s.priority = o.priority;
    s.cpu = o.cpu;
    const rt::RealtimeReport r = rt::apply_realtime(s);
    std::size_t from = 0;
    while (from < r.warnings.size()) {
        std::size_t to = r.warnings.find('\n', from);
        if (to == std::string::npos) to = r.warnings.size();
        if (to > from) spdlog::warn("{} (running on without it)", std::string_view(r.warnings).substr(from, to - from));
        from = to + 1;
    }
}

}  // namespace

RunSummary summarize(const MasterNode& node, const MasterOptions& o, LogWriter* log, const drv::Counters& transport) {
    RunSummary s;
    s.modules = node.slots().size();
    s.rate_hz = o.rate_hz;
    s.controller = to_string(o.controller);
    s.profile = std::string(proto::to_string(o.profile));
    s.bus = o.bus == drv::BusKind::can ? "can" : "eth";
    for (const auto& m : node.slots()) s.module_names.push_back(m.info.name);
    if (log) log->finish(s);
    s.duration_s = static_cast<double>(s.cycles) / o.rate_hz;
    const CycleOutcome& last = node.outcome();
    if (last.stop != StopKind::none) {
        s.stopped_reason = node.describe(last);
        if (last.module >= 0) s.lost_module = node.slots()[static_cast<std::size_t>(last.module)].info.name;
    }
    s.master_side = node.counters();
    s.master_side.kernel_drops = transport.rx_queue_overflows;
    s.on_loss = to_string(o.on_loss);
    s.ended_held = node.ended_held();
    s.events = node.events();
    return s;
}

int run_master(const MasterOptions& o, drv::Transport& transport, const drv::Address& group) {
    std::unique_ptr<MasterNode> node;
    try {
        node = std::make_unique<MasterNode>(o, group, transport.max_payload());
    } catch (const MasterError& e) {
        spdlog::error("{}", e.what());
        return e.exit_code();
    }
    // Every send is checked: a refused frame is counted (and fails a start-up).
    auto send = [&](const NodeStep& step) {
        for (const TxFrame& f : step.send) {
            const drv::Status s = transport.send(f.to, f.message());
            if (s != drv::Status::ok) node->send_failed(f, s);
        }
    };
    std::unique_ptr<rt::SpscRing<CycleRecord>> ring;
    std::unique_ptr<LogWriter> log;
    std::array<std::uint8_t, kFrameBytes> rx{};
    bool cyclic_wait = false;
    // Frames handled after the deadline before the tick is forced: a full cycle's replies.
    constexpr int kMaxQueuedPastDeadline = 2 * static_cast<int>(kMaxModules) + 8;
    int past_deadline = 0;
    int resumes_seen = o.resume ? o.resume->load(std::memory_order_relaxed) : 0;
    // Heap allocations of this (the real-time) thread from the enable to the end of the loop:
    // start-up (discovery, configuration, the logger) is before it. What the node's spare
    // admission allocates (MasterNode::management_allocations) is counted apart.
    std::optional<rt::AllocationGuard> rt_allocs;
    std::int64_t armed_ns = 0;
    bool seen = false;
    std::uint64_t first_cycle = 0;
    std::int64_t first_after_ns = 0;
    auto cycles_run = [&] { return node->has_runtime() ? node->runtime().cycles_run : 0; };
    auto cyclic_allocations = [&] { return rt_allocs ? rt_allocs->allocations() - node->management_allocations() : 0; };
    auto check_allocations = [&] {  // once per pass: when the cyclic path first allocated
        if (rt_allocs && !seen && cyclic_allocations() != 0) {
            seen = true;
            first_cycle = cycles_run();
            first_after_ns = rt::now_ns() - armed_ns;
        }
    };
    MessagePrinter printer(*node);
    // --status-socket: a thread of its own answers from the logger's figures and an atomic phase
    // (docs/master.md, "Live status"); `live` is published once the logger runs.
    struct LiveView {
        LogWriter* log = nullptr;
        std::vector<std::string> names, stations;
    };
    std::unique_ptr<LiveView> live_view;
    std::atomic<LiveView*> live{nullptr};
    std::atomic<int> live_phase{static_cast<int>(node->phase())};
    std::unique_ptr<StatusServer> status;
    if (!o.status_socket.empty()) {
        try {
            status = std::make_unique<StatusServer>(o.status_socket, [&] {
                nlohmann::ordered_json j;
                j["phase"] = to_string(static_cast<MasterPhase>(live_phase.load(std::memory_order_relaxed)));
                const LiveView* v = live.load(std::memory_order_acquire);
                if (v == nullptr) return j;
                j.update(v->log->live_status(v->names, v->stations, kLiveWindowCycles));
                return j;
            });
        } catch (const std::exception& e) {
            spdlog::error("{}", e.what());
            return 2;
        }
        spdlog::info("status: answering on {}", o.status_socket);
    }
    // --trajectory stream:SOCKET: the socket thread and its hand-over to the cycle (docs/streaming.md).
    std::unique_ptr<StreamServer> stream;
    std::optional<StreamFeed> stream_feed;
    if (o.trajectory.kind == TrajectoryKind::stream) {
        try {
            stream = std::make_unique<StreamServer>(o.trajectory.stream);
        } catch (const std::exception& e) {
            spdlog::error("{}", e.what());
            return 2;
        }
        stream_feed.emplace(*stream);
        spdlog::info("stream: listening on {} (docs/streaming.md)", o.trajectory.stream.socket);
    }

    send(node->start(rt::now_ns()));
    while (node->phase() != MasterPhase::done && node->phase() != MasterPhase::failed) {
        live_phase.store(static_cast<int>(node->phase()), std::memory_order_relaxed);
        if (o.interrupt) {
            if (const int sig = o.interrupt->load(std::memory_order_relaxed); sig != 0) node->request_stop(sig);
        }
        if (o.resume) {  // the operator's resume (SIGUSR1)
            if (const int r = o.resume->load(std::memory_order_relaxed); r != resumes_seen) {
                resumes_seen = r;
                send(node->request_resume(rt::now_ns()));
            }
        }
        if (node->phase() == MasterPhase::ready) {
            // All configured: start the logger, go real-time (mlockall can take a while, the
            // modules' watchdogs cannot: they start with ENABLE), then enable.
            try {
                ring = std::make_unique<rt::SpscRing<CycleRecord>>(4096);  // 4 s at 1 kHz of slack for the logger
                // The run's cycles and a second of margin: no sample vector grows while it runs.
                const auto expected = static_cast<std::size_t>(o.duration_s * o.rate_hz + o.rate_hz);
                log = std::make_unique<LogWriter>(*ring, node->slots().size(), o.log_csv, o.console_statistics,
                                                  expected);
            } catch (const std::exception& e) {
                spdlog::error("{}", e.what());
                return 2;
            }
            log->start();
            node->set_cycle_ring(ring.get());
            if (status) {
                live_view = std::make_unique<LiveView>();
                live_view->log = log.get();
                for (const auto& slot : node->slots()) {
                    live_view->names.push_back(slot.info.name);
                    live_view->stations.push_back(drv::to_string(slot.info.station));
                }
                live.store(live_view.get(), std::memory_order_release);
            }
            if (stream) {  // the joints' limits from the descriptors, before the loop goes real-time
                std::vector<StreamJointLimits> limits;
                for (const auto& slot : node->slots())
                    limits.push_back(stream_limits(slot.info.descriptor.limits, o.trajectory.stream.max_acceleration));
                stream->configure(o.rate_hz, std::move(limits));
            }
            apply_realtime(o);
            send(node->enable(rt::now_ns()));
            armed_ns = rt::now_ns();
            rt_allocs.emplace();
            continue;
        }
        check_allocations();
        const bool running = node->cycling();
        if (running != cyclic_wait) {  // spin (if asked) only while replies are awaited in the cycle
            cyclic_wait = running;
            transport.set_wait_mode(running ? o.wait_mode : drv::WaitMode::sleep);
        }
        const std::int64_t deadline = node->next_deadline_ns();
        if (running && node->runtime().phase == CyclePhase::idle) {
            // Between cycles: sleep to the wake-up (absolute deadline: no drift). Frames that
            // come meanwhile are read in the next exchange (and counted late there).
            if (stream_feed) stream_feed->before_cycle(*node, node->runtime(), deadline);
            rt::sleep_until_ns(deadline);
            send(node->tick(rt::now_ns()));
            continue;
        }
        // Frames already queued come first, even past the deadline (they arrived in time);
        // then the deadline's tick. A flood of frames cannot hold the tick off for long.
        drv::Received info;
        const drv::Status s = transport.receive(rx, deadline, info);
        const std::int64_t now = rt::now_ns();
        const bool frame = s == drv::Status::ok || s == drv::Status::truncated;
        if (frame) send(node->handle(std::span<const std::uint8_t>(rx.data(), info.length), info.source, now));
        past_deadline = frame && now >= deadline ? past_deadline + 1 : 0;
        if (!frame || past_deadline > kMaxQueuedPastDeadline) {
            past_deadline = 0;
            send(node->tick(now));
        }
    }
    check_allocations();
    live_phase.store(static_cast<int>(node->phase()), std::memory_order_relaxed);
    const std::uint64_t rt_allocations = cyclic_allocations();
    transport.set_wait_mode(drv::WaitMode::sleep);
    if (stream) stream->stop();  // the last replies written to the client
    printer.finish();
    if (node->phase() == MasterPhase::failed) {
        if (log) {  // stop the logger thread; nothing ran, so nothing is summarised
            RunSummary unused;
            log->finish(unused);
        }
        spdlog::error("{}", node->error());
        return node->exit_code();
    }

    const RunSummary s = summarize(*node, o, log.get(), transport.counters());
    if (!o.json.empty()) {
        try {
            nlohmann::ordered_json j = summary_object(s);
            // null: the loop never enabled the arm, so there was no real-time part to count.
            j["rt_allocations"] = rt_allocs ? nlohmann::ordered_json(rt_allocations) : nlohmann::ordered_json();
            j["rt_first_allocation"] =
                seen ? nlohmann::ordered_json{{"cycle", first_cycle},
                                              {"after_enable_s", 1e-9 * static_cast<double>(first_after_ns)}}
                     : nlohmann::ordered_json();
            // The spare admission's (docs/master.md, "Recovery"): not the cyclic path's.
            j["management_allocations"] =
                rt_allocs ? nlohmann::ordered_json(node->management_allocations()) : nlohmann::ordered_json();
            if (stream) j["stream"] = stream_summary(*stream, *stream_feed);
            support::write_json(j, o.json);
        } catch (const std::exception& e) {
            spdlog::error("{}", e.what());
        }
    }
    const bool failed = node->outcome().stop != StopKind::none;
    if (failed && node->ended_held())
        spdlog::error("the run ended with the arm held: {}", *s.stopped_reason);
    else if (failed)
        spdlog::error("arm stopped: {}", *s.stopped_reason);
    spdlog::info(
        "{} cycles, missed {}, comm p50/p99/max {:.0f}/{:.0f}/{:.0f} us, wake p99 {:.0f} us, lost replies {}, "
        "tracking rms {:.3g} rad (max {:.3g}); master side: send errors {}, kernel drops {}, rejected frames {}",
        s.cycles, s.missed_deadlines, s.comm_p50, s.comm_p99, s.comm_max, s.wake_p99, s.lost_replies, s.tracking_rms,
        s.tracking_max, s.master_side.send_errors, s.master_side.kernel_drops, s.master_side.rejected_frames);
    return failed ? 1 : 0;
}

}  // namespace vdc::master
