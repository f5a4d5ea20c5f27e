// The stream's hand-over to the control cycle (stream_feed.hpp).
#include "vdcbus/master/stream_feed.hpp"

#include "vdcbus/master/resume_ramp.hpp"

namespace vdc::master {

void StreamFeed::reply(StreamNoticeKind kind, const StreamSetpoint& sp, std::string_view why) noexcept {
    notice_.kind = kind;
    notice_.client = sp.client;
    notice_.seq = sp.seq;
    notice_.reason = why;
    notice_.n = 0;
    server_.notify(notice_);
}

void StreamFeed::before_cycle(const MasterNode& node, MasterRuntime& m, std::int64_t wake_ns) noexcept {
    StreamFollower* f = m.trajectory ? m.trajectory->stream() : nullptr;
    if (f == nullptr) return;
    // The newest of what came since the last cycle; the rest are answered SKIP.
    const int newest = pop_newest(
        buf_, [this](StreamSetpoint& sp) { return server_.pop_setpoint(sp); },
        [this](const StreamSetpoint& older) {
            reply(StreamNoticeKind::skip, older);
            ++c_.skipped;
        });
    const bool running = node.phase() == MasterPhase::running && m.started && !m.held;
    // The trajectory time this cycle will evaluate (close_a: the resume warp after a recovery).
    double t = m.started ? static_cast<double>(wake_ns - m.t_start_ns) * 1e-9 : 0.0;
    if (m.started && m.ramp_s > 0.0) t = resume_warp(t, m.ramp_s).s;
    if (newest >= 0) {
        const StreamSetpoint& sp = buf_[static_cast<std::size_t>(newest)];
        if (!running) {
            reply(StreamNoticeKind::reject, sp,
                  m.held || node.phase() != MasterPhase::running
                      ? "not running: the master holds the arm (a module is lost or resuming)"
                      : "not running: the arm has not started its first cycle");
            ++c_.rejected;
        } else if (const StreamVerdict v = f->take(sp, t); v.taken) {
            reply(StreamNoticeKind::ack, sp);
            ++c_.taken;
        } else {
            reply(StreamNoticeKind::reject, sp, v.reason.view());
            ++c_.rejected;
        }
    }
    const StreamMode mode = !m.started ? (node.phase() == MasterPhase::running ? StreamMode::starting : StreamMode::held)
                            : !running ? StreamMode::held
                                       : f->mode(t);
    if (mode == StreamMode::holding && mode_ == StreamMode::streaming) ++c_.timeouts;
    if (mode != mode_ || ++since_state_ >= kStateEvery) {
        since_state_ = 0;
        mode_ = mode;
        notice_.kind = StreamNoticeKind::state;
        notice_.client = 0;
        notice_.seq = 0;
        notice_.reason = std::string_view{};
        notice_.mode = mode;
        notice_.t_s = t;
        notice_.n = 0;
        if (mode == StreamMode::held) {  // the measured pose the arm is held at
            notice_.n = static_cast<std::uint32_t>(m.n);
            for (std::size_t k = 0; k < m.n; ++k) notice_.q[k] = m.q[k];
        } else if (mode != StreamMode::starting) {
            std::array<JointSetpoint, kMaxModules> d{};
            f->evaluate(t, std::span<JointSetpoint>(d.data(), m.n));
            notice_.n = static_cast<std::uint32_t>(m.n);
            for (std::size_t k = 0; k < m.n; ++k) notice_.q[k] = d[k].position;
        }
        server_.notify(notice_);
    }
}

nlohmann::ordered_json stream_summary(const StreamServer& server, const StreamFeed& feed) {
    const StreamServerCounters s = server.counters();
    const StreamFeedCounters& f = feed.counters();
    const std::string last = server.last_refusal();
    return {{"socket", server.path()},
            {"connections", s.connections},
            {"received", s.received},
            {"taken", f.taken},
            {"skipped", f.skipped},
            {"rejected", s.refused},
            {"rejected_in_cycle", f.rejected},
            {"timeouts", f.timeouts},
            {"mode_at_end", to_string(feed.mode())},
            {"last_rejection", last.empty() ? nlohmann::ordered_json() : nlohmann::ordered_json(last)},
            {"notices_dropped", s.notices_dropped}};
}

}  // namespace vdc::master
