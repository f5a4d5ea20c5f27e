// One control cycle, top to bottom (docs/master.md walks through it):
//   wait for the wake-up → A request → A replies (deadline) → Step 2 → B (split past the
//   MTU; B triggers C) → C replies (deadline) → Step 6 → D → record to the log ring.
// The ctc and pid baselines replace Steps 2-6 with their own law and send τ in D.
#include "vdcbus/master/control_cycle.hpp"

#include <algorithm>

#include "vdcbus/protocol/cyclic.hpp"
#include "vdcbus/protocol/management.hpp"
#include "vdcbus/rt/realtime.hpp"

namespace vdc::master {
namespace {

constexpr std::uint16_t kMasterRunning = 2;  // header status bits 0-2 of the master

enum class Phase { a, c };

double us(std::int64_t ns) { return static_cast<double>(ns) * 1e-3; }

std::span<const std::uint8_t> frame(const MasterRuntime& m, std::size_t length) {
    return {m.tx.data(), length};
}

// The chain position (0-based) of a reply's sender, or -1 if the address, session or MAC is
// not that of a configured module of this bus (insertion / masquerade, docs/protocol.md §3.2).
int sender_index(const MasterRuntime& m, std::uint8_t address, std::uint16_t session, const drv::MacAddress& mac) {
    if (address == 0 || address > m.n || session != m.session) return -1;
    const int k = address - 1;
    return m.mac[k] == mac ? k : -1;
}

// Sort one received frame into this cycle's replies. Stale (earlier cycle) or out-of-phase
// replies are counted late and discarded; a module's fault report stops the arm.
void count_late(CycleRecord& rec, int k) {
    ++rec.late_replies;
    if (rec.late[k] < 255) ++rec.late[k];
}

void handle_frame(MasterRuntime& m, Phase phase, std::span<const std::uint8_t> bytes, const drv::MacAddress& src,
                  CycleRecord& rec) {
    const auto view = proto::decode_message(bytes);
    if (!view.ok()) {
        ++rec.rejected_frames;
        return;
    }
    switch (view.value.header.type) {
        case proto::MsgType::a_reply: {
            const auto r = proto::decode_a_reply(bytes, m.proto);
            const int k = r.ok() ? sender_index(m, r.value.address, r.value.header.session, src) : -1;
            if (k < 0) { ++rec.rejected_frames; return; }
            if (r.value.header.cycle != m.cycle || phase != Phase::a) { count_late(rec, k); return; }
            if (!m.a_replies.mark(static_cast<std::size_t>(k))) return;  // duplicate
            m.q[k] = r.value.value.joint_position;
            if (r.value.value.has_joint_velocity) m.qd[k] = r.value.value.joint_velocity;
            return;
        }
        case proto::MsgType::c_reply: {
            const auto r = proto::decode_c_reply(bytes, m.proto);
            const int k = r.ok() ? sender_index(m, r.value.address, r.value.header.session, src) : -1;
            if (k < 0) { ++rec.rejected_frames; return; }
            if (r.value.header.cycle != m.cycle || phase != Phase::c) { count_late(rec, k); return; }
            if (!m.c_replies.mark(static_cast<std::size_t>(k))) return;
            m.c[k] = r.value.value;
            return;
        }
        case proto::MsgType::status_report: {
            const auto r = proto::decode_status_report(bytes);
            if (!r.ok()) { ++rec.rejected_frames; return; }
            const int k = sender_index(m, r.value.header.address, r.value.header.session, src);
            if (k >= 0 && m.fault_module < 0 &&
                (r.value.body.state == proto::ModuleState::fault || r.value.body.reason == proto::ReportReason::fault_raised)) {
                m.fault_module = k;
                m.fault_bits = r.value.body.fault_bits;
            }
            return;
        }
        default: return;  // management traffic of other masters etc.: not ours to act on
    }
}

// Receive until every module has answered in this phase or the deadline passes.
void collect_replies(MasterRuntime& m, Phase phase, std::int64_t deadline, CycleRecord& rec) {
    ReplyTracker& tracker = phase == Phase::a ? m.a_replies : m.c_replies;
    while (tracker.outstanding() > 0 && m.fault_module < 0) {
        drv::Received info;
        const drv::Status s = m.transport->receive(m.rx, deadline, info);
        if (s == drv::Status::timed_out) break;
        if (s == drv::Status::ok)
            handle_frame(m, phase, std::span<const std::uint8_t>(m.rx.data(), info.length), info.source.mac, rec);
        else if (rt::now_ns() >= deadline)
            break;
    }
}

// B or D for all modules, in as many frames as the MTU needs (consecutive `first` ranges).
template <class Value, class Encode>
void send_split(MasterRuntime& m, proto::Exchange x, std::span<const Value> values, Encode encode) {
    const std::size_t per = proto::max_packages_per_message(x, m.proto.profile);
    const proto::MessageContext ctx{m.cycle, m.session, kMasterRunning, {}};
    for (std::size_t first = 0; first < values.size(); first += per) {
        const std::size_t count = std::min(per, values.size() - first);
        const proto::Encoded e = encode(m.tx, m.proto, ctx, static_cast<std::uint8_t>(first + 1), values.subspan(first, count));
        if (e.ok()) m.transport->send(m.group, frame(m, e.length));
    }
}

}  // namespace

CycleOutcome run_control_cycle(MasterRuntime& m, std::int64_t wake_ns) noexcept {
    const std::size_t n = m.n;
    CycleRecord rec{};
    CycleOutcome out{};

    // ---- Wait for the wake-up (absolute deadline: no drift). ----
    rt::sleep_until_ns(wake_ns);
    const std::int64_t t_wake = rt::now_ns();
    rec.wakeup_latency_us = us(t_wake - wake_ns);
    ++m.cycle;  // one counter value for all four exchanges of this period
    const std::int64_t a_deadline = wake_ns + m.a_budget_ns;
    const std::int64_t c_deadline = wake_ns + m.c_budget_ns;

    // ---- Step 1: Communication A (request all, collect q_k [, q̇_k] until the A deadline). ----
    m.a_replies.begin_cycle();
    const proto::MessageContext ctx{m.cycle, m.session, kMasterRunning, {}};
    const proto::Encoded areq = proto::encode_a_request(m.tx, m.proto, ctx, 1, static_cast<std::uint8_t>(n));
    const std::int64_t t_a = rt::now_ns();
    m.transport->send(m.group, frame(m, areq.length));
    collect_replies(m, Phase::a, a_deadline, rec);
    const std::int64_t t_a_done = rt::now_ns();
    rec.phase_a_us = us(t_a_done - t_a);
    // A module that did not answer keeps its last q (held); past hold_cycles it is lost.
    rec.lost_a_mask = m.a_replies.end_cycle();
    const int lost_a = m.a_replies.lost(m.hold_cycles);

    auto finish = [&](std::int64_t t_end) {
        rec.cycle = m.cycles_run++;
        rec.n = static_cast<std::uint32_t>(n);
        for (std::size_t k = 0; k < n; ++k) {
            rec.q[k] = m.q[k];
            rec.q_d[k] = m.desired[k].position;
            rec.tau[k] = m.tau[k];
        }
        out.missed = t_end > wake_ns + m.period_ns;
        rec.missed = out.missed ? 1 : 0;
        if (m.ring) m.ring->push(rec);
        return out;
    };
    if (lost_a >= 0 || m.fault_module >= 0) {
        out.stop = lost_a >= 0 ? StopKind::lost_a : StopKind::fault;
        out.module = lost_a >= 0 ? lost_a : m.fault_module;
        out.count = lost_a >= 0 ? m.a_replies.consecutive(static_cast<std::size_t>(lost_a)) : 0;
        out.fault_bits = m.fault_bits;
        return finish(rt::now_ns());
    }

    // compact16 carries no q̇: re-create it from q (correction 3, docs/vdc-math.md).
    if (m.proto.profile == proto::Profile::compact16)
        for (std::size_t k = 0; k < n; ++k) m.qd[k] = m.qd_filter[k].update(m.q[k]);

    // Smooth start: the trajectory begins at the position measured in the first cycle.
    if (!m.started) {
        m.trajectory->start(std::span<const double>(m.q.data(), n));
        m.t_start_ns = wake_ns;
        m.started = true;
    }
    const double t = static_cast<double>(wake_ns - m.t_start_ns) * 1e-9;
    rec.t_s = t;
    const std::span<JointSetpoint> desired(m.desired.data(), n);
    m.trajectory->evaluate(t, desired);
    const std::span<const double> q(m.q.data(), n), qd(m.qd.data(), n);

    if (m.controller == Controller::vdc) {
        // ---- Step 2: required velocities, velocities, gravity in every B_k (seed eqs. 6-8). ----
        const bool analytic = m.proto.profile == proto::Profile::full32;
        required_velocities(m.chain, m.chain_data, q, qd, desired, analytic, std::span<CommB>(m.b.data(), n));

        // ---- Step 3: Communication B (broadcast; each module answers with C after its Step 4). ----
        m.c_replies.begin_cycle();
        const std::int64_t t_b = rt::now_ns();
        send_split(m, proto::Exchange::B, std::span<const CommB>(m.b.data(), n), proto::encode_b);

        // ---- Step 5: Communication C (collect F_kr until the C deadline; missing ones held). ----
        collect_replies(m, Phase::c, c_deadline, rec);
        rec.phase_bc_us = us(rt::now_ns() - t_b);
        rec.lost_c_mask = m.c_replies.end_cycle();
        const int lost_c = m.c_replies.lost(m.hold_cycles);
        if (lost_c >= 0 || m.fault_module >= 0) {
            out.stop = lost_c >= 0 ? StopKind::lost_c : StopKind::fault;
            out.module = lost_c >= 0 ? lost_c : m.fault_module;
            out.count = lost_c >= 0 ? m.c_replies.consecutive(static_cast<std::size_t>(lost_c)) : 0;
            out.fault_bits = m.fault_bits;
            return finish(rt::now_ns());
        }

        // ---- Step 6: force propagation tip → base, projection torques D_k (seed eq. 18). ----
        projection_torques(m.chain, m.chain_data, std::span<const CommC>(m.c.data(), n), std::span<CommD>(m.d.data(), n));
        for (std::size_t k = 0; k < n; ++k) m.tau[k] = m.d[k].projection_torque;
    } else {
        // Baselines: the master computes the joint torque; D carries it to `--controller torque` modules.
        const std::span<double> tau(m.tau.data(), n);
        if (m.controller == Controller::ctc)
            m.ctc->compute(q, qd, desired, tau);
        else
            m.pid->compute(q, qd, desired, static_cast<double>(m.period_ns) * 1e-9, tau);
        for (std::size_t k = 0; k < n; ++k) m.d[k].projection_torque = m.tau[k];
    }

    // ---- Step 7: Communication D (broadcast; each module runs Step 8 and commands its torque). ----
    send_split(m, proto::Exchange::D, std::span<const CommD>(m.d.data(), n), proto::encode_d);
    const std::int64_t t_d = rt::now_ns();
    rec.comm_us = us(t_d - t_a);

    // ---- Hand the record to the logger thread (lock-free ring; dropped if full). ----
    return finish(t_d);
}

}  // namespace vdc::master
