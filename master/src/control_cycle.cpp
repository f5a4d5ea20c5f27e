// One control cycle, top to bottom (docs/master.md walks through it):
//   wake-up → A request → A replies (until all in or the A deadline) → Step 2 → B (split by
//   the transport's frame size; B triggers C) → C replies (deadline) → Step 6 → D → record.
// The ctc and pid baselines replace Steps 2-6 with their own law and send τ in D.
#include "vdcbus/master/control_cycle.hpp"

#include <algorithm>
#include <cmath>
#include <optional>

#include "vdcbus/master/resume_ramp.hpp"
#include "vdcbus/protocol/cyclic.hpp"
#include "vdcbus/protocol/management.hpp"

namespace vdc::master {
namespace {

constexpr std::uint16_t kMasterRunning = 2;  // header status bits 0-2 of the master

double us(std::int64_t ns) { return static_cast<double>(ns) * 1e-3; }

// The chain position (0-based) of a reply's sender, or -1 if the address, session or station (MAC, CAN node) is
// not that of a configured module of this bus (insertion / masquerade, docs/protocol.md §3.2).
int sender_index(const MasterRuntime& m, std::uint8_t address, std::uint16_t session, const drv::Address& station) {
    if (address == 0 || address > m.n || session != m.session) return -1;
    const int k = address - 1;
    return m.station[k] == station ? k : -1;
}

void count_late(MasterRuntime& m, int k) {
    ++m.rec.late_replies;
    ++m.counters.late_replies;
    if (m.rec.late[k] < 255) ++m.rec.late[k];
}

void reject(MasterRuntime& m) {
    ++m.rec.rejected_frames;
    ++m.counters.rejected_frames;
}

// One A or C reply: kept only if it comes from one of our modules, belongs to this cycle and
// to the exchange being collected, and is its sender's first. True: the exchange is complete.
template <class Reply, class Store>
bool take_reply(MasterRuntime& m, const proto::Decoded<Reply>& r, const drv::Address& source, CyclePhase exchange,
                ReplyTracker& replies, Store store) {
    const int k = r.ok() ? sender_index(m, r.value.address, r.value.header.session, source) : -1;
    if (k < 0) {
        reject(m);
        return false;
    }
    if (r.value.header.cycle != m.cycle || m.phase != exchange) {
        count_late(m, k);
        return false;
    }
    if (!replies.mark(static_cast<std::size_t>(k))) {
        ++m.counters.duplicate_replies;
        return false;
    }
    store(k, r.value.value);
    // A running module's every reply says it is enabled and not in fault: one that is not has
    // faulted (or was stopped) and its report was lost. It is a fault like a reported one.
    const bool healthy = (r.value.status & proto::kPkgEnabled) != 0 && (r.value.status & proto::kPkgFault) == 0;
    if (!m.held && !healthy && m.fault_module < 0) {
        m.fault_module = k;
        m.fault_bits = 0;
        m.fault_in_reply = true;
    }
    return replies.outstanding() == 0;
}

// Encode one message into the next frame of `tx` for `to`; an encode failure is counted.
template <class Encode>
void emit(MasterRuntime& m, TxQueue& tx, const drv::Address& to, Encode encode) {
    TxFrame* f = tx.next();
    if (f == nullptr) {
        ++m.counters.encode_errors;
        return;
    }
    const proto::Encoded e = encode(std::span<std::uint8_t>(f->bytes.data(), std::min(f->bytes.size(), m.max_message_bytes)));
    if (!e.ok()) {
        ++m.counters.encode_errors;
        return;
    }
    tx.commit(to, e.length);
}

// B or D for all modules, in as many frames as the transport's frame size needs
// (consecutive `first` ranges).
template <class Value, class Encode>
void emit_split(MasterRuntime& m, TxQueue& tx, proto::Exchange x, std::span<const Value> values, Encode encode) {
    const std::size_t fit = proto::max_packages_per_message(x, m.proto.profile, 0, m.max_message_bytes);
    const std::size_t per = m.one_package_per_message ? std::min<std::size_t>(fit, 1) : fit;
    if (per == 0) {  // this transport's frames cannot carry one package (MasterNode refuses it at start-up)
        ++m.counters.encode_errors;
        return;
    }
    const proto::MessageContext ctx{m.cycle, m.session, kMasterRunning, {}};
    for (std::size_t first = 0; first < values.size(); first += per) {
        const std::size_t count = std::min(per, values.size() - first);
        emit(m, tx, m.group, [&](std::span<std::uint8_t> out) {
            return encode(out, m.proto, ctx, static_cast<std::uint8_t>(first + 1), values.subspan(first, count));
        });
    }
}

// The cycle's record to the logger thread (lock-free ring; dropped if full), and the end of
// the period's work.
CycleOutcome end_cycle(MasterRuntime& m, std::int64_t now_ns, CycleOutcome out) {
    CycleRecord& rec = m.rec;
    rec.cycle = m.cycles_run++;
    rec.n = static_cast<std::uint32_t>(m.n);
    for (std::size_t k = 0; k < m.n; ++k) {
        rec.q[k] = m.q[k];
        rec.q_d[k] = m.desired[k].position;
        rec.tau[k] = m.tau[k];
    }
    rec.slot_state = m.slot_state;
    rec.fault_module = m.fault_module;
    rec.fault_bits = m.fault_module >= 0 ? m.fault_bits : 0;
    out.missed = now_ns > m.wake_ns + m.period_ns;
    rec.missed = out.missed ? 1 : 0;
    if (m.ring) m.ring->push(rec);
    m.phase = CyclePhase::idle;
    return out;
}

// Close one exchange: count who missed it into `lost_mask` (their last values are held). A
// module past hold_cycles, or one that reported a fault, ends the cycle: the outcome says who.
std::optional<CycleOutcome> close_exchange(MasterRuntime& m, ReplyTracker& replies, StopKind lost_kind,
                                           std::uint64_t& lost_mask, std::int64_t now_ns) {
    lost_mask = replies.end_cycle();
    const int lost = replies.lost(m.hold_cycles);
    if (lost < 0 && m.fault_module < 0) return std::nullopt;
    CycleOutcome out;
    out.stop = lost >= 0 ? lost_kind : StopKind::fault;
    out.module = lost >= 0 ? lost : m.fault_module;
    out.count = lost >= 0 ? replies.consecutive(static_cast<std::size_t>(lost)) : 0;
    out.fault_bits = m.fault_bits;
    out.fault_in_reply = lost < 0 && m.fault_in_reply;
    return end_cycle(m, now_ns, out);
}

}  // namespace

std::int64_t cycle_deadline(const MasterRuntime& m) noexcept {
    switch (m.phase) {
        case CyclePhase::a: return m.wake_ns + m.a_budget_ns;
        case CyclePhase::c: return m.wake_ns + m.c_budget_ns;
        case CyclePhase::idle: break;
    }
    return m.wake_ns;
}

void begin_cycle(MasterRuntime& m, std::int64_t now_ns, TxQueue& tx) noexcept {
    m.rec = CycleRecord{};
    m.rec.wakeup_latency_us = us(now_ns - m.wake_ns);
    ++m.cycle;  // one counter value for all four exchanges of this period
    // ---- Step 1: Communication A (request all, collect q_k [, q̇_k] until the A deadline). ----
    m.a_replies.begin_cycle();
    const proto::MessageContext ctx{m.cycle, m.session, kMasterRunning, {}};
    emit(m, tx, m.group, [&](std::span<std::uint8_t> out) {
        return proto::encode_a_request(out, m.proto, ctx, 1, static_cast<std::uint8_t>(m.n));
    });
    m.t_a_ns = now_ns;
    m.phase = CyclePhase::a;
}

bool accept_reply(MasterRuntime& m, const proto::MessageView& v, const drv::Address& source) noexcept {
    switch (v.header.type) {
        case proto::MsgType::a_reply:
            return take_reply(m, proto::decode_a_reply(v, m.proto), source, CyclePhase::a, m.a_replies,
                              [&](int k, const CommA& a) {
                                  m.q[k] = a.joint_position;
                                  if (a.has_joint_velocity) m.qd[k] = a.joint_velocity;
                              });
        case proto::MsgType::c_reply:
            return take_reply(m, proto::decode_c_reply(v, m.proto), source, CyclePhase::c, m.c_replies,
                              [&](int k, const CommC& c) { m.c[k] = c; });
        case proto::MsgType::status_report: {
            const auto r = proto::decode_status_report(v);
            if (!r.ok()) { reject(m); return false; }
            const int k = sender_index(m, r.value.header.address, r.value.header.session, source);
            if (k >= 0 && m.fault_module < 0 &&
                (r.value.body.state == proto::ModuleState::fault || r.value.body.reason == proto::ReportReason::fault_raised)) {
                m.fault_module = k;
                m.fault_bits = r.value.body.fault_bits;
                m.fault_in_reply = false;
                return m.phase != CyclePhase::idle;  // close the open exchange now: the arm stops
            }
            return false;
        }
        default: return false;  // management traffic of other masters etc.: not ours to act on
    }
}

CycleOutcome close_a(MasterRuntime& m, std::int64_t now_ns, TxQueue& tx) noexcept {
    const std::size_t n = m.n;
    m.rec.phase_a_us = us(now_ns - m.t_a_ns);
    if (m.held) {
        // Held (every module stopped): A only keeps the bus alive and measures the pose the arm
        // will resume from. Who answers is the node's business (after_cycle), not a stop.
        m.rec.lost_a_mask = m.a_replies.end_cycle();
        m.rec.held = 1;
        for (std::size_t k = 0; k < n; ++k) {
            m.desired[k] = {m.q[k], 0.0, 0.0};
            m.tau[k] = 0.0;
        }
        m.rec.comm_us = m.rec.phase_a_us;
        return end_cycle(m, now_ns, {});
    }
    // A module that did not answer keeps its last q (held); past hold_cycles it is lost.
    if (auto stop = close_exchange(m, m.a_replies, StopKind::lost_a, m.rec.lost_a_mask, now_ns)) return *stop;

    // Smooth start: the trajectory begins at the position measured in the first cycle in
    // which every module answered; until then no B or D is sent (the modules' watchdogs allow
    // it). After a resume it begins the same way, at the pose the brakes held.
    if (!m.started) {
        if (m.rec.lost_a_mask != 0) return end_cycle(m, now_ns, {});
        m.trajectory->start(std::span<const double>(m.q.data(), n));
        m.t_start_ns = m.wake_ns;
        m.started = true;
    }
    // compact16 carries no q̇: re-create it from q (correction 3, docs/vdc-math.md).
    if (m.proto.profile == proto::Profile::compact16)
        for (std::size_t k = 0; k < n; ++k) m.qd[k] = m.qd_filter[k].update(m.q[k]);

    const double t = static_cast<double>(m.wake_ns - m.t_start_ns) * 1e-9;
    m.rec.t_s = t;
    const std::span<JointSetpoint> desired(m.desired.data(), n);
    if (m.ramp_s > 0.0) {  // after a resume: start at rest (resume_ramp.hpp)
        const TimeWarp w = resume_warp(t, m.ramp_s);
        m.trajectory->evaluate(w.s, desired);
        apply_warp(w, desired);
    } else {
        m.trajectory->evaluate(t, desired);
    }
    const std::span<const double> q(m.q.data(), n), qd(m.qd.data(), n);
    // A joint that does not follow (a collision, a slipping gear, a drive that applies nothing)
    // stops the arm instead of being driven harder: no B or D goes out this cycle.
    for (std::size_t k = 0; k < n; ++k) {
        const double e = m.desired[k].position - m.q[k];
        if (!(std::abs(e) <= m.following_error[k])) {
            CycleOutcome out;
            out.stop = StopKind::following_error;
            out.module = static_cast<int>(k);
            out.error = e;
            m.rec.comm_us = m.rec.phase_a_us;
            return end_cycle(m, now_ns, out);
        }
    }

    if (m.controller == Controller::vdc) {
        // ---- Step 2: required velocities, velocities, gravity in every B_k (seed eqs. 6-8). ----
        const bool analytic = m.proto.profile == proto::Profile::full32;
        required_velocities(m.chain, m.chain_data, q, qd, desired, analytic, std::span<CommB>(m.b.data(), n));
        // ---- Step 3: Communication B (to all; each module answers with C after its Step 4). ----
        m.c_replies.begin_cycle();
        m.t_b_ns = now_ns;
        emit_split(m, tx, proto::Exchange::B, std::span<const CommB>(m.b.data(), n), proto::encode_b);
        m.phase = CyclePhase::c;
        return {};
    }
    // Baselines: the master computes the joint torque; D carries it to `--controller torque` modules.
    const std::span<double> tau(m.tau.data(), n);
    if (m.controller == Controller::ctc)
        m.ctc->compute(q, qd, desired, tau);
    else
        m.pid->compute(q, qd, desired, static_cast<double>(m.period_ns) * 1e-9, tau);
    for (std::size_t k = 0; k < n; ++k) m.joint_torque[k].joint_torque = m.tau[k];
    emit_split(m, tx, proto::Exchange::D, std::span<const proto::JointTorqueCommand>(m.joint_torque.data(), n),
               proto::encode_d_joint_torque);
    m.rec.comm_us = us(now_ns - m.t_a_ns);
    return end_cycle(m, now_ns, {});
}

CycleOutcome close_c(MasterRuntime& m, std::int64_t now_ns, TxQueue& tx) noexcept {
    const std::size_t n = m.n;
    // ---- Step 5: Communication C closed (missing F_kr held; past hold_cycles: lost). ----
    m.rec.phase_bc_us = us(now_ns - m.t_b_ns);
    if (auto stop = close_exchange(m, m.c_replies, StopKind::lost_c, m.rec.lost_c_mask, now_ns)) return *stop;

    // ---- Step 6: force propagation tip → base, projection torques D_k (seed eq. 18). ----
    projection_torques(m.chain, m.chain_data, std::span<const CommC>(m.c.data(), n), std::span<CommD>(m.d.data(), n));
    for (std::size_t k = 0; k < n; ++k) m.tau[k] = m.d[k].projection_torque;
    // ---- Step 7: Communication D (to all; each module runs Step 8 and commands its torque). ----
    emit_split(m, tx, proto::Exchange::D, std::span<const CommD>(m.d.data(), n), proto::encode_d);
    m.rec.comm_us = us(now_ns - m.t_a_ns);
    return end_cycle(m, now_ns, {});
}

}  // namespace vdc::master
