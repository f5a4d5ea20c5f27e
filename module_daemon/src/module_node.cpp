#include "vdcbus/module_daemon/module_node.hpp"

#include <algorithm>
#include <cmath>

#include "vdcbus/protocol/cyclic.hpp"
#include "vdcbus/protocol/message.hpp"

namespace vdc::moduled {
namespace {

// Joint faults that stop the module. missed_command is not one: the drive applied zero
// for one period because a command was late, which the watchdog already bounds.
constexpr drv::FaultBits kFatalJointFaults = drv::fault::encoder | drv::fault::over_current |
                                            drv::fault::over_temperature | drv::fault::position_limit |
                                            drv::fault::communication | drv::fault::drive_internal |
                                            drv::fault::command_watchdog;

std::uint32_t wire_fault_bits(drv::FaultBits f) {
    std::uint32_t w = 0;
    if (f & drv::fault::encoder) w |= proto::fault::encoder;
    if (f & drv::fault::over_current) w |= proto::fault::over_current;
    if (f & drv::fault::over_temperature) w |= proto::fault::over_temperature;
    if (f & drv::fault::position_limit) w |= fault::position_limit;
    if (f & (drv::fault::communication | drv::fault::drive_internal)) w |= fault::joint_link;
    if (f & drv::fault::command_watchdog) w |= proto::fault::cycle_watchdog;  // the drive's own watchdog
    return w;
}

}  // namespace

ReplyFrame* ModuleNode::Out::next(bool to_sender) {
    if (n >= frames.size()) return nullptr;
    ReplyFrame* f = &frames[n];
    f->to_sender = to_sender;
    f->bus_keyed = false;
    f->length = 0;
    return f;
}

ModuleNode::ModuleNode(const ModuleDescriptor& descriptor, const ControlGains& gains, const NodeIdentity& identity,
                       const NodeOptions& options, drv::JointHardware& joint,
                       rt::SpscRing<TransitionRecord>* transitions, JointAtStart at_start)
    : descriptor_(descriptor),
      identity_(identity),
      options_(options),
      joint_(joint),
      transitions_(transitions),
      model_(make_module_model(descriptor, gains)),
      data_(make_module_data(model_, 1e-3, 100.0)) {
    if (options_.watchdog_periods == 0) options_.watchdog_periods = 1;
    if (options_.fixed_address != 0) address_ = options_.fixed_address;
    // Safe power-on state whatever the hardware was left in.
    if (at_start == JointAtStart::make_safe) torque_off();
}

// ---------------------------------------------------------------- dispatch

HandleResult ModuleNode::handle(std::span<const std::uint8_t> message, std::int64_t now_ns, bool unicast,
                                std::span<ReplyFrame> frames, bool from_master,
                                std::span<const std::uint8_t> sender, std::int64_t received_ns) noexcept {
    HandleResult r;
    Out out{frames, 0};
    ++c_.frames;
    received_ns_ = received_ns != 0 && received_ns <= now_ns ? received_ns : now_ns;
    check_watchdog(now_ns, out);  // a D arriving after the expiry does not rescue the module

    // The only CRC check of this frame: the handlers decode the checked view.
    const auto m = proto::decode_message(message);
    if (!m.ok()) {
        count_decode_error(m.error);
    } else {
        const proto::MessageView& v = m.value;
        // Once configured, commands come only from the station whose CONFIGURE was accepted
        // (the edge says which: `from_master`), whatever session id they carry: a session id
        // is read off the wire by anyone. Discovery and descriptor reads change nothing.
        const auto t = v.header.type;
        const bool command = t == proto::MsgType::state_command || t == proto::MsgType::a_request ||
                             t == proto::MsgType::b || t == proto::MsgType::d;
        const bool to_master = t == proto::MsgType::a_reply || t == proto::MsgType::c_reply ||
                               t == proto::MsgType::discovery_reply || t == proto::MsgType::descriptor_read_reply ||
                               t == proto::MsgType::status_report;
        if (to_master) {
            ++c_.not_addressed;  // module → master traffic of other modules (a shared medium)
        } else if (!authentic(v, message, sender, now_ns)) {
            // refused before anything of it is used (counted by reason)
        } else if (command && session_ != 0 && !from_master) {
            ++c_.foreign_source;
        } else {
            switch (v.header.type) {
                case proto::MsgType::discovery_request: on_discovery(v, out); break;
                case proto::MsgType::descriptor_read_request: on_descriptor_read(v, unicast, out); break;
                case proto::MsgType::diagnostics_request: on_diagnostics(v, unicast, out); break;
                case proto::MsgType::configure: on_configure(v, unicast, from_master, sender, now_ns, r, out); break;
                case proto::MsgType::state_command: on_state_command(v, unicast, now_ns, out); break;
                case proto::MsgType::a_request: on_a_request(v, now_ns, out); break;
                case proto::MsgType::b: on_b(v, now_ns, out); break;
                case proto::MsgType::d: on_d(v, now_ns, out); break;
                default: ++c_.not_addressed; break;  // module → master traffic of other modules
            }
        }
    }
    check_joint_faults(now_ns, out);
    tag_replies(out);
    r.replies = out.n;
    return r;
}

bool ModuleNode::authentic(const proto::MessageView& m, std::span<const std::uint8_t> message,
                           std::span<const std::uint8_t> sender, std::int64_t now) noexcept {
    if (!options_.auth) {
        // A master with the key, or a forger with a copied tag: either way the operator should know.
        if (m.header.tag_length >= proto::kAuthTagBytes)
            note_auth(AuthNotice::tagged_without_key, ++c_.tagged_without_key, now);
        return true;
    }
    // The key comes from the header alone (docs/protocol.md §3.7), before the payload is read.
    const proto::KeyRole role = proto::key_role(m.header);
    const proto::AuthKey* key = &*options_.auth;
    if (role != proto::KeyRole::bus) {
        if (!session_keys_) {
            ++c_.auth_no_session;
            return false;
        }
        // An A request only reads the joint (a held arm reads a spare configured into it
        // before the resume's ENABLE confirms it); B, D and group commands wait for the confirmation.
        if (role == proto::KeyRole::group && !confirmed_ && m.header.type != proto::MsgType::a_request) {
            ++c_.auth_unconfirmed;
            return false;
        }
        key = role == proto::KeyRole::group ? &group_key_ : &module_key_;
    }
    const proto::AuthCheck verdict = role == proto::KeyRole::group && options_.group_tag_memo != nullptr
                                         ? options_.group_tag_memo->check(m, message, *key, sender)
                                         : proto::check_auth_tag(m, message, *key, sender);
    switch (verdict) {
        case proto::AuthCheck::ok:
            // Only the master that got our nonce can tag with our module key: the session is its.
            if (role == proto::KeyRole::module) confirmed_ = true;
            return true;
        case proto::AuthCheck::no_tag: note_auth(AuthNotice::no_tag, ++c_.auth_no_tag, now); return false;
        case proto::AuthCheck::wrong_key_id:
        case proto::AuthCheck::wrong_length: note_auth(AuthNotice::wrong_key, ++c_.auth_wrong_key, now); return false;
        case proto::AuthCheck::bad_tag: note_auth(AuthNotice::bad_tag, ++c_.auth_bad_tag, now); return false;
    }
    return false;
}

void ModuleNode::note_auth(AuthNotice what, std::uint64_t count, std::int64_t now) noexcept {
    std::uint64_t p = 1;
    while (p < count && p <= UINT64_MAX / 10) p *= 10;
    if (p != count || transitions_ == nullptr) return;  // the 1st, 10th, 100th, ...
    TransitionRecord r;
    r.t_ns = now;
    r.cycle = cycle_;
    r.from = r.to = sm_.state();
    r.kind = RecordKind::auth;
    r.auth = what;
    r.count = count;
    transitions_->push(r);
}

void ModuleNode::tag_replies(Out& out) noexcept {
    if (!options_.auth) return;
    const std::span<const std::uint8_t> me(options_.identity.data(), options_.identity_size);
    for (std::size_t i = 0; i < out.n; ++i) {
        ReplyFrame& f = out.frames[i];
        // Discovery and descriptor replies go under the bus key; A and C replies and reports in
        // a session under our module key; the reply to CONFIGURE carries our new nonce.
        const auto type = static_cast<proto::MsgType>(f.bytes[1]);
        const bool session_keyed = !f.bus_keyed && session_keys_ && type != proto::MsgType::discovery_reply &&
                                   type != proto::MsgType::descriptor_read_reply &&
                                   type != proto::MsgType::diagnostics_reply;
        const proto::Encoded e =
            session_keyed ? proto::add_auth_tag(f.bytes, f.length, module_key_, me)
                          : proto::add_auth_tag(f.bytes, f.length, *options_.auth, me, f.bus_keyed ? &nonce_ : nullptr);
        if (e.ok()) f.length = e.length;  // cannot fail: every reply is a whole message with room for the tag
    }
}

std::size_t ModuleNode::tick(std::int64_t now_ns, std::span<ReplyFrame> frames) noexcept {
    Out out{frames, 0};
    joint_.poll(false);
    check_watchdog(now_ns, out);
    check_joint_faults(now_ns, out);
    tag_replies(out);
    return out.n;
}

void ModuleNode::count_decode_error(proto::Error e) {
    if (e == proto::Error::bad_crc)
        ++c_.crc_errors;
    else if (e == proto::Error::not_addressed)
        ++c_.not_addressed;
    else
        ++c_.decode_errors;
}

// ---------------------------------------------------------------- management

void ModuleNode::on_discovery(const proto::MessageView& msg, Out& out) {
    const auto d = proto::decode_discovery_request(msg);
    if (!d.ok()) return count_decode_error(d.error);
    apply(Event::discovery, 0, proto::ReportResult::accepted);
    proto::DiscoveryReply v;
    v.name = identity_.name;
    v.serial = identity_.serial;
    v.firmware_major = identity_.firmware_major;
    v.firmware_minor = identity_.firmware_minor;
    v.firmware_patch = identity_.firmware_patch;
    v.descriptor_length = static_cast<std::uint32_t>(identity_.descriptor_text.size());
    v.descriptor_hash = identity_.descriptor_hash;
    v.profiles = options_.profiles;
    v.state = wire_state(sm_.state());
    ReplyFrame* f = out.next(true);
    if (f == nullptr) {
        ++c_.replies_dropped;
        return;
    }
    const auto e = proto::encode_discovery_reply(f->bytes, {cycle_, session_, header_status(), {}}, cfg_.profile,
                                                 address_, v);
    if (e.ok()) {
        f->length = e.length;
        ++out.n;
    }
}

void ModuleNode::on_descriptor_read(const proto::MessageView& msg, bool unicast, Out& out) {
    const auto d = proto::decode_descriptor_read_request(msg);
    if (!d.ok()) return count_decode_error(d.error);
    const bool for_me = unicast || (address_ != proto::kUnconfigured && d.value.header.address == address_);
    if (!for_me) {
        ++c_.not_addressed;
        return;
    }
    const auto total = identity_.descriptor_text.size();
    const std::size_t offset = d.value.body.offset;
    if (offset > total) {
        ++c_.management_rejected;
        return;
    }
    const std::size_t len = std::min<std::size_t>(d.value.body.length, total - offset);
    ReplyFrame* f = out.next(true);
    if (f == nullptr) {
        ++c_.replies_dropped;
        return;
    }
    proto::DescriptorReadReply v;
    v.offset = static_cast<std::uint32_t>(offset);
    v.total_length = static_cast<std::uint32_t>(total);
    v.chunk = identity_.descriptor_text.subspan(offset, len);
    const auto e = proto::encode_descriptor_read_reply(f->bytes, {cycle_, session_, header_status(), {}},
                                                       cfg_.profile, address_, v);
    if (e.ok()) {
        f->length = e.length;
        ++out.n;
    }
}

// Read-only, from any station (an operator tool beside a running master): nothing changes, the
// reply goes to the asker under the bus key, its header cycle echoing the request's token.
void ModuleNode::on_diagnostics(const proto::MessageView& msg, bool unicast, Out& out) {
    const auto d = proto::decode_diagnostics_request(msg);
    if (!d.ok()) return count_decode_error(d.error);
    const std::uint8_t to = d.value.header.address;
    if (!unicast && to != proto::kBroadcast && (address_ == proto::kUnconfigured || to != address_)) {
        ++c_.not_addressed;
        return;
    }
    ReplyFrame* f = out.next(true);
    if (f == nullptr) {
        ++c_.replies_dropped;
        return;
    }
    const auto clip = [](std::uint64_t n) { return n > 0xFFFFFFFFull ? 0xFFFFFFFFu : static_cast<std::uint32_t>(n); };
    proto::DiagnosticsReply v;
    v.state = wire_state(sm_.state());
    v.flags = static_cast<std::uint8_t>((owned_ ? proto::kDiagOwned : 0) | (confirmed_ ? proto::kDiagConfirmed : 0));
    v.session = session_;
    v.fault_bits = fault_bits_;
    v.saturation_count = saturation_count();
    v.owner = owner_;  // kept after the session ended: commands still come only from it
    v.watchdog_periods = static_cast<std::uint16_t>(std::min(options_.watchdog_periods, 0xFFFFu));
    namespace dg = proto::diag;
    v.counters[dg::frames] = clip(c_.frames);
    v.counters[dg::crc_errors] = clip(c_.crc_errors);
    v.counters[dg::decode_errors] = clip(c_.decode_errors);
    v.counters[dg::wrong_session] = clip(c_.wrong_session);
    v.counters[dg::stale_cycle] = clip(c_.stale_cycle + c_.cycle_not_newer + c_.cycle_beyond_window);
    v.counters[dg::foreign_source] = clip(c_.foreign_source + c_.configure_refused_owned);
    v.counters[dg::auth_refused] = clip(c_.auth_no_tag + c_.auth_wrong_key + c_.auth_bad_tag + c_.auth_no_session +
                                        c_.auth_unconfirmed + c_.auth_bus_keyed_command + c_.management_not_newer);
    v.counters[dg::a_replies] = clip(c_.a_replies);
    v.counters[dg::torques_applied] = clip(c_.torque_commands);
    v.counters[dg::held_b] = clip(c_.d_with_held_b);
    v.counters[dg::d_too_old] = clip(c_.d_too_old);
    v.counters[dg::watchdog_trips] = clip(c_.watchdog_trips);
    v.counters[dg::limit_trips] = clip(c_.limit_trips);
    v.counters[dg::hardware_faults] = clip(c_.hardware_faults + c_.hardware_refusals);
    const auto e = proto::encode_diagnostics_reply(f->bytes, {d.value.header.cycle, session_, header_status(), {}},
                                                   cfg_.profile, address_, v);
    if (e.ok()) {
        f->length = e.length;
        ++out.n;
    }
}

void ModuleNode::on_configure(const proto::MessageView& msg, bool unicast, bool from_master,
                              std::span<const std::uint8_t> sender, std::int64_t now, HandleResult& r, Out& out) {
    if (!unicast) {  // docs/protocol.md §5.3: CONFIGURE goes to the module's own MAC (or CAN node id)
        ++c_.not_addressed;
        return;
    }
    // Another master may take the node over only once its session has ended (docs/protocol.md §5.3).
    if (owned_ && !from_master) {
        ++c_.configure_refused_owned;
        ++c_.management_rejected;
        log({false, sm_.state(), sm_.state()}, Event::configure, now, proto::ReportResult::rejected_state);
        status_report(proto::ReportReason::configure_reply, proto::ReportResult::rejected_state, true, out);
        return;
    }
    // With the bus key a CONFIGURE carries the master's nonce: without it no session keys.
    if (options_.auth && !proto::carries_nonce(msg)) {
        ++c_.auth_wrong_key;
        return;
    }
    const auto d = proto::decode_configure(msg);
    if (!d.ok()) {
        count_decode_error(d.error);
        if (d.error == proto::Error::bad_field) {  // a well-formed frame with a value out of range
            ++c_.management_rejected;
            log({false, sm_.state(), sm_.state()}, Event::configure, now, proto::ReportResult::rejected_invalid);
            status_report(proto::ReportReason::configure_reply, proto::ReportResult::rejected_invalid, true, out);
        }
        return;
    }
    const proto::Configure& v = d.value.body;
    const std::uint8_t need =
        v.profile == proto::Profile::compact16 ? proto::kProfileCompact16Bit : proto::kProfileFull32Bit;
    const bool wrong_address = options_.fixed_address != 0 && v.address != options_.fixed_address;
    if ((options_.profiles & need) == 0 || wrong_address) {
        ++c_.management_rejected;
        log({false, sm_.state(), sm_.state()}, Event::configure, now, proto::ReportResult::rejected_invalid);
        status_report(proto::ReportReason::configure_reply, proto::ReportResult::rejected_invalid, true, out);
        return;
    }
    if (sm_.state() == State::enabled || sm_.state() == State::fault) {
        ++c_.management_rejected;
        log({false, sm_.state(), sm_.state()}, Event::configure, now, proto::ReportResult::rejected_state);
        status_report(proto::ReportReason::configure_reply, proto::ReportResult::rejected_state, true, out);
        return;
    }
    address_ = v.address;
    session_ = v.session;
    owned_ = true;
    owner_ = {};
    std::copy_n(sender.begin(), std::min(sender.size(), owner_.size()), owner_.begin());
    cycle_known_ = false;  // a new configuration starts its own count
    if (options_.auth) {  // docs/protocol.md §3.7: a fresh nonce of ours for every session
        const proto::Nonce master = proto::nonce_of(msg);
        nonce_ = proto::derive_nonce(options_.nonce_seed, ++nonces_drawn_, now);
        group_key_ = proto::derive_group_key(*options_.auth, session_, master);
        module_key_ = proto::derive_module_key(*options_.auth, session_, master, nonce_);
        session_keys_ = true;
        confirmed_ = false;
        master_sequence_ = msg.header.cycle;
    }
    cfg_.profile = v.profile;
    cfg_.scales = v.scales;
    rate_hz_ = v.cycle_rate_hz;
    period_ns_ = static_cast<std::int64_t>(std::llround(1e9 / static_cast<double>(rate_hz_)));
    dt_ = 1.0 / static_cast<double>(rate_hz_);
    joint_.set_cycle_period(period_ns_);  // a CAN drive times its SYNC to the cycle
    // The drive's own watchdog, one period behind ours: with this daemon alive ours trips first
    // and names the cause; with it dead or frozen the drive still takes the torque off.
    joint_.set_command_watchdog(static_cast<std::int64_t>(options_.watchdog_periods + 1) * period_ns_);
    // Re-creation corner below Nyquist: rate/4 keeps the bilinear pre-warp well conditioned.
    const double cutoff = std::min(options_.recreation_cutoff_hz, 0.25 * static_cast<double>(rate_hz_));
    data_ = make_module_data(model_, dt_, cutoff);
    velocity_filter_.configure(cutoff, dt_);
    have_cycle_ = false;
    b_done_ = d_done_ = false;
    apply(Event::configure, now, proto::ReportResult::accepted);
    r.accepted_configure = true;
    status_report(proto::ReportReason::configure_reply, proto::ReportResult::accepted, true, out);
}

void ModuleNode::on_state_command(const proto::MessageView& msg, bool unicast, std::int64_t now, Out& out) {
    const auto d = proto::decode_state_command(msg);
    if (!d.ok()) {
        count_decode_error(d.error);
        return;
    }
    const auto& h = d.value.header;
    const auto cmd = d.value.body;
    if (h.address != proto::kBroadcast && h.address != address_) {
        ++c_.not_addressed;
        return;
    }
    // Only the owning master's station gets here once configured (handle). Stop is obeyed
    // whatever its session (the safe direction: a restarted master on that station can stop
    // the arm); everything else must carry our session. The one exception is a takeover: RESET
    // in fault, unicast, of a new session (the master was restarted; its old session died with
    // it). Faults only clear; the new master must still CONFIGURE.
    const bool takeover = cmd == proto::StateCommandCode::reset && unicast && session_ != 0 && sm_.state() == State::fault;
    if (cmd != proto::StateCommandCode::stop && h.session != session_ && !takeover) {
        ++c_.wrong_session;
        return;
    }
    if (options_.auth && session_ != 0) {
        // In a session only a takeover RESET comes under the bus key (the restarted master has
        // none of ours); every other command is the session's, with a management sequence that
        // moves forward, so a captured command of this session cannot be played again.
        if (proto::key_role(h) == proto::KeyRole::bus) {
            if (!takeover) {
                ++c_.auth_bus_keyed_command;
                return;
            }
        } else if (!proto::cycle_newer(h.cycle, master_sequence_)) {
            ++c_.management_not_newer;
            return;
        } else {
            master_sequence_ = h.cycle;
        }
    }
    Event e = Event::stop;
    switch (cmd) {
        case proto::StateCommandCode::enable: e = Event::enable; break;
        case proto::StateCommandCode::disable: e = Event::disable; break;
        case proto::StateCommandCode::stop: e = Event::stop; break;
        case proto::StateCommandCode::reset: e = Event::reset; break;
    }
    proto::ReportResult result = proto::ReportResult::accepted;
    if (e == Event::enable && sm_.state() == State::configured) {
        if ((joint_.faults() & kFatalJointFaults) != 0 || !joint_.enable()) {
            ++c_.hardware_refusals;
            result = proto::ReportResult::rejected_state;
        } else {
            // The brake stays on until the first torque (on_d): released now, the joint would
            // move under gravity with no torque until the next D.
            // Fresh re-creation history: the last samples are from before the pause.
            for (auto& f : data_.required_acceleration_filter) f.reset();
            velocity_filter_.reset();
            have_cycle_ = false;
            step4_valid_ = false;  // a held B may only be one of this enable's
            held_b_run_ = 0;
            watchdog_deadline_ns_ = now + static_cast<std::int64_t>(options_.watchdog_periods) * period_ns_;
        }
    } else if (e == Event::reset && sm_.state() == State::fault) {
        joint_.clear_faults();
        if ((joint_.faults() & kFatalJointFaults) != 0)
            result = proto::ReportResult::rejected_state;
        else
            fault_bits_ = 0;  // cleared before the transition is logged
    }
    if (result == proto::ReportResult::accepted) {
        const State before = sm_.state();
        const Transition t = apply(e, now, proto::ReportResult::accepted);
        if (!t.accepted) {
            result = proto::ReportResult::rejected_state;
        } else {
            if (before == State::enabled && t.to == State::configured) torque_off();
            // Its master's STOP or RESET ends the session's hold on the node; its ENABLE renews it.
            if (e == Event::stop || e == Event::reset) owned_ = false;
            if (e == Event::enable) owned_ = true;
        }
    } else {
        log({false, sm_.state(), sm_.state()}, e, now, result);
    }
    if (result != proto::ReportResult::accepted) ++c_.management_rejected;
    status_report(proto::ReportReason::state_command_reply, result, true, out);
}

// ---------------------------------------------------------------- cyclic

bool ModuleNode::cyclic_allowed() {
    const State s = sm_.state();
    if (s == State::configured || s == State::enabled || s == State::fault) return true;
    ++c_.ignored_in_state;
    return false;
}

void ModuleNode::on_a_request(const proto::MessageView& msg, std::int64_t now, Out& out) {
    if (!cyclic_allowed()) return;
    const auto d = proto::decode_a_request(msg, cfg_);
    if (!d.ok()) return count_decode_error(d.error);
    const auto& a = d.value;
    if (a.header.session != session_) {
        ++c_.wrong_session;
        return;
    }
    if (address_ < a.first || address_ - a.first >= a.count) {
        ++c_.not_addressed;
        return;
    }
    if (!fresh_cycle(a.header.cycle)) return;
    ++c_.a_requests;
    if (!open_period(a.header.cycle, now, out)) return;

    CommA value{q_, cfg_.profile == proto::Profile::full32, qd_};
    ReplyFrame* f = out.next(true);
    if (f == nullptr) {
        ++c_.replies_dropped;
    } else {
        const auto e = proto::encode_a_reply(f->bytes, cfg_, {cycle_, session_, header_status(), {}}, address_,
                                             package_status(), value);
        if (e.ok()) {
            f->length = e.length;
            c_.encoder_saturated += e.saturated;
            ++c_.a_replies;
            ++out.n;
        }
    }
    check_limits(now, out);
}

bool ModuleNode::fresh_cycle(std::uint32_t cycle) {
    // Freshness (FSoE black channel): within a configuration the cycle only moves forward, and
    // by at most the watchdog's periods: a node that missed more has faulted anyway, so a
    // counter further ahead is not its master's next cycle. A refused frame moves nothing.
    if (!cycle_known_) return true;
    if (!proto::cycle_newer(cycle, cycle_)) {
        ++c_.cycle_not_newer;
        return false;
    }
    if (cycle - cycle_ > options_.watchdog_periods) {
        ++c_.cycle_beyond_window;
        return false;
    }
    return true;
}

bool ModuleNode::open_period(std::uint32_t cycle, std::int64_t now, Out& out) {
    cycle_known_ = true;
    // A new period: B and D must now carry this cycle (FSoE black channel: repetition,
    // reordering and delay are found by the counter).
    drop_late_d();  // frames of a newer cycle were queued behind it: overtaken
    have_cycle_ = true;
    cycle_ = cycle;
    last_sent_cycle_ = cycle_;
    b_done_ = d_done_ = false;

    drv::JointReading jr;
    if (!joint_.read(jr)) {
        ++c_.joint_read_failures;
        if (sm_.state() == State::enabled) raise_fault(proto::fault::encoder, now, out);
        return false;
    }
    q_ = jr.position;
    // One sample per period, so one derivative sample per period (correction 3, docs/vdc-math.md).
    const double filtered = velocity_filter_.update(q_);
    qd_ = jr.has_velocity ? jr.velocity : filtered;
    return true;
}

// A B or D of a newer cycle than the last A request: that request was lost. The period opens
// here (the joint is read now), so one lost frame costs one reply, not the period's torque.
bool ModuleNode::open_period_without_a(std::uint32_t cycle, std::int64_t now, Out& out) {
    if (have_cycle_ && cycle == cycle_) return true;
    if (!cycle_known_ || !proto::cycle_newer(cycle, cycle_) || cycle - cycle_ > options_.watchdog_periods) {
        ++c_.stale_cycle;
        return false;
    }
    ++c_.a_request_missed;
    if (!open_period(cycle, now, out)) return false;
    check_limits(now, out);
    return sm_.state() == State::enabled || sm_.state() == State::configured;
}

void ModuleNode::check_limits(std::int64_t now, Out& out) {
    if (sm_.state() != State::enabled) return;
    const auto& lim = descriptor_.limits;
    std::uint32_t bits = 0;
    if (!(q_ >= lim.position_min && q_ <= lim.position_max)) bits |= fault::position_limit;
    if (!(std::abs(qd_) <= lim.velocity)) bits |= fault::velocity_limit;
    if (bits != 0) {
        ++c_.limit_trips;
        raise_fault(bits, now, out);
    }
}

void ModuleNode::on_b(const proto::MessageView& msg, std::int64_t now, Out& out) {
    if (!cyclic_allowed()) return;
    const auto d = proto::decode_b_for(msg, cfg_, address_);
    if (!d.ok()) return count_decode_error(d.error);
    const auto& b = d.value;
    if (b.header.session != session_) {
        ++c_.wrong_session;
        return;
    }
    if (!open_period_without_a(b.header.cycle, now, out)) return;
    if (b_done_) {
        ++c_.stale_cycle;
        return;
    }
    ++c_.b_received;
    if (options_.controller == ControllerMode::torque) {
        ++c_.b_ignored_torque_mode;
        return;
    }
    if (sm_.state() != State::enabled) {  // Step 4 adapts: only while the joint is driven
        ++c_.ignored_in_state;
        return;
    }
    b_done_ = true;
    // Step 4 (seed eqs. 9-17) with this cycle's q_k, q̇_k.
    const CommC c = required_net_force(model_, data_, q_, qd_, b.value, dt_);
    step4_valid_ = true;
    held_b_run_ = 0;
    ReplyFrame* f = out.next(true);
    if (f == nullptr) {
        ++c_.replies_dropped;
        return;
    }
    const auto e =
        proto::encode_c_reply(f->bytes, cfg_, {cycle_, session_, header_status(), {}}, address_, package_status(), c);
    if (e.ok()) {
        f->length = e.length;
        c_.encoder_saturated += e.saturated;
        ++c_.c_replies;
        ++out.n;
    }
}

void ModuleNode::on_d(const proto::MessageView& msg, std::int64_t now, Out& out) {
    if (!cyclic_allowed()) return;
    // Same bytes, two meanings: VDC's projection torque D_k (Step 8 input) or, in torque mode,
    // the baselines' joint torque τ_k (applied within the torque limit below).
    const bool torque_mode = options_.controller == ControllerMode::torque;
    proto::Decoded<proto::DPackage> vdc_d;
    proto::Decoded<proto::DJointTorque> joint_d;
    if (torque_mode)
        joint_d = proto::decode_d_joint_torque_for(msg, cfg_, address_);
    else
        vdc_d = proto::decode_d_for(msg, cfg_, address_);
    const proto::Error error = torque_mode ? joint_d.error : vdc_d.error;
    if (error != proto::Error::ok) return count_decode_error(error);
    const proto::Header& h = torque_mode ? joint_d.value.header : vdc_d.value.header;
    if (h.session != session_) {
        ++c_.wrong_session;
        return;
    }
    if (!open_period_without_a(h.cycle, now, out)) return;
    if (d_done_) {
        ++c_.stale_cycle;
        return;
    }
    const double value = torque_mode ? joint_d.value.value.joint_torque : vdc_d.value.value.projection_torque;
    if (now - received_ns_ > period_ns_) {
        // It waited behind a stall of this thread for more than a period. With frames queued
        // behind it, the next cycle's D overtakes it (playing a backlog would apply several
        // periods' torques within microseconds); alone, it is still the newest torque the master
        // sent, better than the drive's older one. Which of the two is known once the edge has
        // emptied the queue: queue_drained() applies it, the next period's frames drop it.
        late_d_ = LateD{true, cycle_, session_, value};
        return;
    }
    apply_d(value, now, out);
}

void ModuleNode::drop_late_d() noexcept {
    if (!late_d_.pending) return;
    late_d_.pending = false;
    ++c_.d_too_old;
}

std::size_t ModuleNode::queue_drained(std::int64_t now_ns, std::span<ReplyFrame> frames) noexcept {
    if (!late_d_.pending) return 0;
    Out out{frames, 0};
    late_d_.pending = false;
    if (late_d_.cycle != cycle_ || late_d_.session != session_) {  // defensive: open_period drops it
        ++c_.d_too_old;
        return 0;
    }
    if (d_done_) {  // a repeat of it came in time and was applied
        ++c_.stale_cycle;
        return 0;
    }
    ++c_.d_late_applied;
    apply_d(late_d_.value, now_ns, out);
    tag_replies(out);
    return out.n;
}

// The D of the open period (seed Step 8), once: `value` is D_k, or the baselines' τ_k in torque
// mode.
void ModuleNode::apply_d(double value, std::int64_t now, Out& out) {
    const bool torque_mode = options_.controller == ControllerMode::torque;
    ++c_.d_received;
    if (sm_.state() != State::enabled) {  // no torque before enabled (nor in fault)
        ++c_.ignored_in_state;
        return;
    }
    double tau = 0.0;
    if (torque_mode) {
        tau = value;
    } else {
        if (!b_done_) {
            // This cycle's B was lost. Step 8 then uses the last Step 4's products (required
            // joint velocity and acceleration, the distal link's share: one period old, so off by
            // at most one period's change) with this cycle's q̇_k, for at most held_b_periods
            // cycles in a row; after that no torque (the drive holds its last one until its
            // watchdog, and the node's watchdog bounds a longer run).
            if (!step4_valid_ || held_b_run_ >= options_.held_b_periods) {
                ++c_.d_without_b;
                return;
            }
            ++held_b_run_;
            ++c_.d_with_held_b;
            data_.joint_velocity = qd_;
        }
        tau = joint_control_torque(model_, data_, CommD{value}, dt_);  // Step 8 (seed eqs. 19-23)
    }
    d_done_ = true;
    if (!std::isfinite(tau)) {
        raise_fault(fault::non_finite, now, out);
        return;
    }
    const double lim = descriptor_.limits.torque;
    if (std::abs(tau) > lim) {
        tau = std::copysign(lim, tau);
        ++c_.torque_clamped;
    }
    // A valid D: the watchdog restarts from now.
    watchdog_deadline_ns_ = now + static_cast<std::int64_t>(options_.watchdog_periods) * period_ns_;
    last_torque_ = tau;
    if (joint_.command_torque(tau)) {
        ++c_.torque_commands;
        if (!brake_released_) {  // the first torque since ENABLE is applied: now the brake may let go
            joint_.set_brake(false);
            brake_released_ = true;
        }
    } else {
        ++c_.hardware_refusals;
        raise_fault(fault::joint_link, now, out);
    }
}

// ---------------------------------------------------------------- safety

void ModuleNode::check_watchdog(std::int64_t now, Out& out) {
    if (sm_.state() != State::enabled || now < watchdog_deadline_ns_) return;
    ++c_.watchdog_trips;
    owned_ = false;  // its master is silent: the session has ended
    raise_fault(proto::fault::cycle_watchdog, now, out);
}

void ModuleNode::check_joint_faults(std::int64_t now, Out& out) {
    const State s = sm_.state();
    if (s != State::configured && s != State::enabled) return;
    const drv::FaultBits f = joint_.faults();
    if (f == 0) return;
    if ((f & drv::fault::missed_command) != 0 && (f & kFatalJointFaults) == 0) {
        ++c_.missed_command_reports;
        joint_.clear_faults();
        return;
    }
    if ((f & kFatalJointFaults) == 0) return;
    ++c_.hardware_faults;
    joint_faults_ = f;
    raise_fault(wire_fault_bits(f), now, out);
}

void ModuleNode::torque_off() noexcept {
    drop_late_d();
    joint_.command_torque(0.0);  // refused when not enabled: nothing is applied then anyway
    joint_.disable();
    joint_.set_brake(true);
    brake_released_ = false;
    last_torque_ = 0.0;
}

void ModuleNode::raise_fault(std::uint32_t bits, std::int64_t now, Out& out) {
    torque_off();
    fault_bits_ |= bits;
    watchdog_deadline_ns_ = std::numeric_limits<std::int64_t>::max();
    apply(Event::fault_raised, now, proto::ReportResult::accepted);
    status_report(proto::ReportReason::fault_raised, proto::ReportResult::accepted, false, out);
}

void ModuleNode::safe_stop() noexcept {
    torque_off();
    watchdog_deadline_ns_ = std::numeric_limits<std::int64_t>::max();
}

// ---------------------------------------------------------------- helpers

Transition ModuleNode::apply(Event e, std::int64_t now, proto::ReportResult result) {
    const Transition t = sm_.apply(e);
    if (t.changed() || !t.accepted) log(t, e, now, t.accepted ? result : proto::ReportResult::rejected_state);
    if (sm_.state() != State::enabled) watchdog_deadline_ns_ = std::numeric_limits<std::int64_t>::max();
    return t;
}

void ModuleNode::log(const Transition& t, Event e, std::int64_t now, proto::ReportResult result) {
    if (transitions_ == nullptr) return;
    TransitionRecord r;
    r.t_ns = now;
    r.cycle = cycle_;
    r.fault_bits = fault_bits_;
    r.from = t.from;
    r.to = t.to;
    r.event = e;
    r.result = result;
    transitions_->push(r);
}

void ModuleNode::status_report(proto::ReportReason reason, proto::ReportResult result, bool to_sender, Out& out) {
    ReplyFrame* f = out.next(to_sender);
    if (f == nullptr) {
        ++c_.replies_dropped;
        return;
    }
    proto::StatusReport v;
    v.state = wire_state(sm_.state());
    v.reason = reason;
    v.result = result;
    v.fault_bits = fault_bits_;
    if (reason == proto::ReportReason::configure_reply && result != proto::ReportResult::accepted)
        v.fault_bits |= proto::fault::configuration;
    v.saturation_count = saturation_count();
    // With a key the header's cycle is our management sequence (docs/protocol.md §3.7), and the
    // reply to CONFIGURE (or any report outside a session) goes under the bus key with our nonce.
    f->bus_keyed = reason == proto::ReportReason::configure_reply || !session_keys_;
    const std::uint32_t cycle = options_.auth ? ++sequence_ : last_sent_cycle_;
    const auto e = proto::encode_status_report(f->bytes, {cycle, session_, header_status(), {}}, cfg_.profile,
                                               address_, v);
    if (e.ok()) {
        f->length = e.length;
        ++out.n;
    }
}

std::uint16_t ModuleNode::header_status() const {
    auto s = static_cast<std::uint16_t>(wire_state(sm_.state()));
    if (fault_bits_ != 0 || sm_.state() == State::fault) s |= proto::kStatusFault;
    return s;
}

std::uint8_t ModuleNode::package_status() const {
    std::uint8_t s = 0;
    if (sm_.state() == State::enabled) s |= proto::kPkgEnabled;
    if (sm_.state() == State::fault) s |= proto::kPkgFault;
    return s;
}

std::uint32_t ModuleNode::saturation_count() const {
    const std::uint64_t n = c_.encoder_saturated + c_.torque_clamped;
    return n > 0xFFFFFFFFull ? 0xFFFFFFFFu : static_cast<std::uint32_t>(n);
}

NodeDiagnostics ModuleNode::diagnostics() const noexcept {
    NodeDiagnostics d;
    d.state = sm_.state();
    d.fault_bits = fault_bits_;
    d.address = address_;
    d.session = session_;
    d.cycle = cycle_;
    d.profile = cfg_.profile;
    d.rate_hz = rate_hz_;
    d.joint_position = q_;
    d.joint_velocity = qd_;
    d.last_torque = last_torque_;
    d.joint_faults = joint_faults_;
    for (int i = 0; i < 13; ++i) {
        d.proximal_estimate[static_cast<std::size_t>(i)] = data_.proximal_estimate[i];
        d.distal_estimate[static_cast<std::size_t>(i)] = data_.distal_estimate[i];
    }
    for (int i = 0; i < 4; ++i) d.joint_estimate[static_cast<std::size_t>(i)] = data_.joint_estimate[i];
    d.counters = c_;
    return d;
}

}  // namespace vdc::moduled
