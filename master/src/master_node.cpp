// MasterNode: start-up as states, the control cycle as events, the stop (docs/master.md).
#include "vdcbus/master/master_node.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <utility>

#include "vdcbus/master/control_cycle.hpp"
#include "vdcbus/master/startup.hpp"
#include "vdcbus/protocol/cyclic.hpp"
#include "vdcbus/protocol/management.hpp"
#include "vdcbus/robot/robot_file.hpp"

namespace vdc::master {
namespace {
using proto::MsgType;

constexpr std::uint16_t kMasterIdle = 1;  // header status bits 0-2 of the master
constexpr std::int64_t kNever = std::numeric_limits<std::int64_t>::max();

std::int64_t after(std::int64_t now_ns, double seconds) { return now_ns + static_cast<std::int64_t>(seconds * 1e9); }

const char* command_name(proto::StateCommandCode c) {
    switch (c) {
        case proto::StateCommandCode::enable: return "ENABLE";
        case proto::StateCommandCode::disable: return "DISABLE";
        case proto::StateCommandCode::stop: return "STOP";
        case proto::StateCommandCode::reset: return "RESET";
    }
    return "?";
}
}  // namespace

const char* to_string(SlotState s) {
    switch (s) {
        case SlotState::absent: return "absent";
        case SlotState::discovered: return "discovered";
        case SlotState::described: return "described";
        case SlotState::configured: return "configured";
        case SlotState::enabled: return "enabled";
        case SlotState::held: return "held";
        case SlotState::lost: return "lost";
        case SlotState::faulted: return "faulted";
    }
    return "?";
}

const char* to_string(MasterPhase p) {
    switch (p) {
        case MasterPhase::discovering: return "discovering";
        case MasterPhase::describing: return "describing";
        case MasterPhase::configuring: return "configuring";
        case MasterPhase::ready: return "ready";
        case MasterPhase::enabling: return "enabling";
        case MasterPhase::running: return "running";
        case MasterPhase::held: return "held";
        case MasterPhase::resuming: return "resuming";
        case MasterPhase::stopping: return "stopping";
        case MasterPhase::done: return "done";
        case MasterPhase::failed: return "failed";
    }
    return "?";
}

MasterNode::MasterNode(const MasterOptions& o, const drv::Address& group, std::size_t max_message_bytes)
    : o_(o),
      group_(group),
      // With a key every message carries 16 tag bytes: the encoders get that much less.
      max_message_bytes_(std::min(max_message_bytes, kFrameBytes) - (o.auth ? proto::kAuthTagBytes : 0)) {
    if (!(o_.rate_hz >= 1.0 && o_.rate_hz <= proto::kMaxCycleRateHz))
        throw MasterError(2, "--rate must be in [1, 100000] Hz");
    if (!(o_.a_deadline_fraction > 0.0 && o_.a_deadline_fraction < o_.c_deadline_fraction && o_.c_deadline_fraction < 1.0))
        throw MasterError(2, "reply deadlines must satisfy 0 < --a-deadline < --c-deadline < 1 (fractions of the period)");
    expected_ = o_.expected_modules;
    if (o_.robot) {
        if (expected_ != 0 && expected_ != o_.robot->modules.size())
            throw MasterError(2, "--modules " + std::to_string(expected_) + " but " + o_.robot->source_file + " has " +
                                     std::to_string(o_.robot->modules.size()) + " modules");
        expected_ = o_.robot->modules.size();
    }
    if (expected_ > kMaxModules)
        throw MasterError(2, std::to_string(expected_) + " modules: vdc-master drives at most " + std::to_string(kMaxModules));
    // A descriptor chunk must fit one reply message (10 bytes of offset and total before it).
    const std::size_t room = max_message_bytes_ > proto::message_length(10) ? max_message_bytes_ - proto::message_length(10) : 0;
    descriptor_chunk_ = static_cast<std::uint16_t>(std::min<std::size_t>({o_.descriptor_chunk, room, proto::kMaxDescriptorChunk}));
    if (descriptor_chunk_ == 0 ||
        proto::max_packages_per_message(proto::Exchange::B, o_.profile, 0, max_message_bytes_) == 0)
        throw MasterError(2, "the transport's frames (" + std::to_string(max_message_bytes) +
                                 " bytes) cannot carry a descriptor chunk or one B package of profile " +
                                 std::string(proto::to_string(o_.profile)));
    // The real-time thread's storage for the recovery, made now (docs/master.md, "Recovery").
    events_.reserve(kMaxEvents);
    refused_.reserve(kMaxRefused);
}

MasterNode::~MasterNode() = default;

std::vector<std::string> MasterNode::take_messages() {
    std::vector<std::string> out;
    MasterMessage m;
    while (messages_.pop(m)) out.emplace_back(m.view());
    return out;
}

const MasterCounters& MasterNode::counters() const noexcept { return rt_ ? rt_->counters : startup_counters_; }

std::int64_t MasterNode::next_deadline_ns() const noexcept {
    switch (phase_) {
        case MasterPhase::describing:
        case MasterPhase::configuring: {
            std::int64_t d = kNever;
            for (const auto& s : slots_) d = std::min(d, s.pending.deadline_ns);
            return d;
        }
        case MasterPhase::running: return cycle_deadline(*rt_);
        case MasterPhase::held:
        case MasterPhase::resuming: return std::min(cycle_deadline(*rt_), recovery_deadline_ns());
        case MasterPhase::discovering:
        case MasterPhase::enabling:
        case MasterPhase::stopping: return phase_deadline_ns_;
        case MasterPhase::ready:
        case MasterPhase::done:
        case MasterPhase::failed: break;
    }
    return kNever;
}

// Every frame of this call leaves tagged when there is a key (the encoders left room for it).
NodeStep MasterNode::step_result() {
    if (o_.auth)
        for (TxFrame& f : tx_.frames()) tag(f);
    return NodeStep{std::as_const(tx_).frames(), next_deadline_ns()};
}

void MasterNode::tag(TxFrame& f) noexcept {
    proto::Header h;
    h.type = static_cast<MsgType>(f.bytes[1]);
    h.address = f.bytes[3];
    const auto id = o_.identity.span();
    proto::Encoded e{};
    switch (proto::key_role(h)) {
        case proto::KeyRole::group:
            e = proto::add_auth_tag(f.bytes, f.length, keys_.group(), id);
            break;
        case proto::KeyRole::module:
            // A state command to a module of this session; to one that has no key of it yet (a
            // module left in fault by an earlier master: the takeover RESET) under the bus key,
            // with our nonce.
            if (const StationKey* k = keys_.find(f.to)) {
                e = proto::add_auth_tag(f.bytes, f.length, k->key, id);
                break;
            }
            [[fallthrough]];
        case proto::KeyRole::bus: {
            const bool nonce = h.type == MsgType::configure || h.type == MsgType::state_command;
            e = proto::add_auth_tag(f.bytes, f.length, *o_.auth, id, nonce ? &keys_.master_nonce() : nullptr);
            break;
        }
    }
    if (e.ok()) f.length = e.length;
}

bool MasterNode::authentic(const proto::MessageView& v, std::span<const std::uint8_t> message,
                           const drv::Address& source, MasterCounters& c) noexcept {
    const proto::KeyRole role = proto::key_role(v.header);
    StationKey* peer = nullptr;
    const proto::AuthKey* key = &*o_.auth;
    if (role == proto::KeyRole::group) {
        key = &keys_.group();  // no module sends group frames: only a copy of ours would check
    } else if (role == proto::KeyRole::module) {
        peer = keys_.find(source);
        if (peer == nullptr) {
            ++c.auth_no_session;
            return false;
        }
        key = &peer->key;
    }
    switch (proto::check_auth_tag(v, message, *key, drv::station_bytes(source).span())) {
        case proto::AuthCheck::ok: break;
        case proto::AuthCheck::no_tag: ++c.auth_no_tag; return false;
        case proto::AuthCheck::wrong_key_id:
        case proto::AuthCheck::wrong_length: ++c.auth_wrong_key; return false;
        case proto::AuthCheck::bad_tag: ++c.auth_bad_tag; return false;
    }
    if (v.header.type != MsgType::status_report) return true;
    if (peer != nullptr) {  // a report in the session: its sequence must move forward
        if (!proto::cycle_newer(v.header.cycle, peer->sequence)) {
            ++c.management_not_newer;
            return false;
        }
        peer->sequence = v.header.cycle;
    } else if (proto::carries_nonce(v) && keys_.started()) {
        // A module's acceptance of CONFIGURE brings its nonce: from now on its key is known.
        const auto r = proto::decode_status_report(v);
        if (r.ok() && r.value.body.reason == proto::ReportReason::configure_reply &&
            r.value.body.result == proto::ReportResult::accepted)
            keys_.learn(source, proto::nonce_of(v), v.header.cycle);
    }
    return true;
}

void MasterNode::fail(int code, const std::string& what) {
    phase_ = MasterPhase::failed;
    exit_code_ = code;
    error_ = what;
}

ModuleSlot* MasterNode::slot_of(const drv::Address& station) {
    for (auto& s : slots_)
        if (s.info.station == station) return &s;
    return nullptr;
}

// ---------------------------------------------------------------- start-up

NodeStep MasterNode::start(std::int64_t now_ns) {
    tx_.clear();
    phase_ = MasterPhase::discovering;
    attempt_ = 0;
    send_discovery(now_ns);
    return step_result();
}

void MasterNode::send_discovery(std::int64_t now_ns) {
    ++attempt_;
    TxFrame* f = tx_.next();
    const auto e = proto::encode_discovery_request(f->bytes, {0, 0, kMasterIdle}, o_.profile);
    if (!e.ok()) return fail(1, "cannot encode DISCOVERY_REQUEST");
    tx_.commit(group_, e.length);
    phase_deadline_ns_ = after(now_ns, o_.discovery_window_s);
}

void MasterNode::finish_discovery(std::int64_t now_ns) {
    if (o_.verbose)
        say("discovery attempt {}: {} module(s) answered", attempt_, slots_.size());
    const bool enough = expected_ == 0 ? !slots_.empty() : slots_.size() >= expected_;
    if (!enough && attempt_ < std::max(1, o_.discovery_attempts)) return send_discovery(now_ns);
    // Answers refused for their tag are the usual reason with a key: say so.
    const MasterCounters& c = startup_counters_;
    const std::string auth_hint =
        c.auth_no_tag > 0 ? "; " + std::to_string(c.auth_no_tag) + " answer(s) came without a tag: their vdc-moduled "
                                                                    "runs without the bus key (--auth-key)"
        : c.auth_bad_tag + c.auth_wrong_key > 0
            ? "; " + std::to_string(c.auth_bad_tag + c.auth_wrong_key) +
                  " answer(s) came tagged with another key: give every program the same bus key file"
        : !o_.auth && slots_.empty()
            // A daemon with the key refuses an untagged DISCOVERY and says so in its log.
            ? "; a vdc-moduled with the bus key answers no master without it: if the modules run with "
              "--auth-key, give vdc-master the same key"
            : std::string();
    if (expected_ != 0 && slots_.size() != expected_)
        return fail(1, "discovery: " + std::to_string(slots_.size()) + " module(s) answered, expected " +
                           std::to_string(expected_) + " (check the daemons, the interface and --modules)" + auth_hint);
    if (slots_.empty()) return fail(1, "discovery: no module answered on the bus" + auth_hint);
    if (slots_.size() > kMaxModules)
        return fail(1, std::to_string(slots_.size()) + " modules answered; vdc-master drives at most " +
                           std::to_string(kMaxModules));
    // Every module's descriptor is read at once: one transaction in flight per module.
    phase_ = MasterPhase::describing;
    phase_deadline_ns_ = kNever;
    for (auto& s : slots_) request_chunk(s, s.info, now_ns);
}

// One chunk of `who`'s descriptor (the slot's module at start-up, a candidate in recovery).
void MasterNode::request_chunk(ModuleSlot& s, ModuleInfo& who, std::int64_t now_ns) {
    TxFrame* f = tx_.next();
    if (f == nullptr) return fail(1, "too many frames at once");
    const auto offset = static_cast<std::uint32_t>(who.descriptor_text.size());
    const auto e = proto::encode_descriptor_read_request(f->bytes, {0, 0, kMasterIdle}, o_.profile, who.bus_address,
                                                         {offset, descriptor_chunk_});
    if (!e.ok()) return fail(1, "cannot encode DESCRIPTOR_READ_REQUEST");
    tx_.commit(who.station, e.length);
    ++s.pending.tries;
    s.pending.deadline_ns = after(now_ns, o_.management_timeout_s);
}

void MasterNode::finish_descriptor(ModuleSlot& s, std::int64_t now_ns) {
    try {
        s.info.descriptor = parse_module_yaml(s.info.descriptor_text, "descriptor of module " + label(s.info));
    } catch (const std::exception& e) {
        return fail(1, e.what());
    }
    if (s.info.descriptor.name != s.info.name)
        return fail(1, "module " + label(s.info) + ": descriptor names it '" + s.info.descriptor.name + "'");
    s.state = SlotState::described;
    if (std::all_of(slots_.begin(), slots_.end(), [](const ModuleSlot& x) { return x.state == SlotState::described; }))
        assemble_chain(now_ns);
}

void MasterNode::assemble_chain(std::int64_t now_ns) {
    std::vector<ModuleInfo> modules;
    for (auto& s : slots_) modules.push_back(std::move(s.info));
    try {
        assemble(modules, o_.robot, o_.bus == drv::BusKind::can);
    } catch (const MasterError& e) {
        return fail(e.exit_code(), e.what());
    }
    std::vector<ModuleSlot> ordered(modules.size());
    for (std::size_t k = 0; k < modules.size(); ++k) {
        ordered[k].info = std::move(modules[k]);
        ordered[k].state = SlotState::described;
        if (o_.verbose)
            say("address {} = {} ({}, serial '{}')", ordered[k].info.address, ordered[k].info.name,
                station_text(ordered[k].info.station), ordered[k].info.serial);
    }
    slots_ = std::move(ordered);
    // Recovery reads a candidate's descriptor into the slot while the arm is held, on the
    // real-time thread: its buffers are made now, at their largest (swapped with the slot's
    // own when a candidate is taken, so both are).
    for (auto& s : slots_)
        for (ModuleInfo* who : {&s.info, &s.spare}) {
            who->name.reserve(kNameBytes);
            who->serial.reserve(kSerialBytes);
            who->descriptor_text.reserve(kMaxDescriptorBytes);
        }
    // A session id that differs from the last run's, so stale frames of that run are rejected.
    const auto session = static_cast<std::uint16_t>((static_cast<std::uint64_t>(now_ns) >> 10) % 65535 + 1);
    std::vector<ModuleInfo> infos;
    for (const auto& s : slots_) infos.push_back(s.info);
    try {
        rt_ = make_runtime(o_, infos, session, group_, max_message_bytes_);
        if (o_.auth) keys_.start(*o_.auth, session, o_.session_nonce);
    } catch (const MasterError& e) {
        return fail(e.exit_code(), e.what());
    }
    rt_->counters = startup_counters_;
    phase_ = MasterPhase::configuring;
    for (auto& s : slots_) {
        s.pending = {};
        // Left in fault by a master that is gone (its watchdog tripped): RESET, then CONFIGURE.
        if (s.info.state_at_discovery == proto::ModuleState::fault)
            send_reset(s, s.info, now_ns);
        else
            send_configure(s, s.info, now_ns);
    }
}

void MasterNode::send_reset(ModuleSlot& s, const ModuleInfo& who, std::int64_t now_ns) {
    TxFrame* f = tx_.next();
    if (f == nullptr) return fail(1, "too many frames at once");
    const auto e = proto::encode_state_command(f->bytes, {management_cycle(0), rt_->session, kMasterIdle}, o_.profile, who.bus_address,
                                               proto::StateCommandCode::reset);
    if (!e.ok()) return fail(1, "cannot encode RESET");
    tx_.commit(who.station, e.length);
    s.resetting = true;
    ++s.pending.tries;
    s.pending.deadline_ns = after(now_ns, o_.management_timeout_s);
    if (o_.verbose && s.pending.tries == 1)
        say("module {} ({}) is in fault ({}): RESET before CONFIGURE", who.name, station_text(who.station),
            who.state_at_discovery == proto::ModuleState::fault ? "left by an earlier master"
                                                                : "still enabled by an earlier master");
}

void MasterNode::send_configure(ModuleSlot& s, const ModuleInfo& who, std::int64_t now_ns) {
    TxFrame* f = tx_.next();
    if (f == nullptr) return fail(1, "too many frames at once");
    const auto rate = static_cast<std::uint32_t>(std::llround(o_.rate_hz));
    const proto::Configure cfg{who.address, rt_->proto.profile, rt_->session, rate, rt_->proto.scales};
    const auto e = proto::encode_configure(f->bytes, {management_cycle(0), 0, kMasterIdle}, o_.profile,
                                           who.bus_address, cfg);
    if (!e.ok()) return fail(1, "cannot encode CONFIGURE");
    tx_.commit(who.station, e.length);
    ++s.pending.tries;
    s.pending.deadline_ns = after(now_ns, o_.management_timeout_s);
}

NodeStep MasterNode::enable(std::int64_t now_ns) {
    tx_.clear();
    if (phase_ != MasterPhase::ready) {
        fail(1, std::string("enable() in phase ") + to_string(phase_));
        return step_result();
    }
    rt_->ring = ring_;
    rt_->max_cycles = static_cast<std::uint64_t>(std::llround(o_.duration_s * o_.rate_hz));
    phase_ = MasterPhase::enabling;
    send_state_command(proto::StateCommandCode::enable, now_ns);
    return step_result();
}

// One broadcast, then one STATUS_REPORT per module is awaited (fast: the modules' watchdogs
// start with enable, so the first cycle follows right after).
void MasterNode::send_state_command(proto::StateCommandCode cmd, std::int64_t now_ns) {
    command_ = cmd;
    for (auto& s : slots_) s.command_result = -1;
    phase_deadline_ns_ = after(now_ns, o_.management_timeout_s);
    // With a key, one command per module under its own key: only the master that has a
    // module's nonce can ENABLE it into the session (docs/protocol.md §3.7).
    const std::size_t n = o_.auth ? slots_.size() : 1;
    for (std::size_t k = 0; k < n; ++k) {
        const bool group = !o_.auth;
        TxFrame* f = tx_.next();
        if (f == nullptr) {
            ++rt_->counters.encode_errors;
            return;
        }
        const std::uint8_t address = group ? proto::kBroadcast : slots_[k].info.address;
        const auto e = proto::encode_state_command(f->bytes, {management_cycle(rt_->cycle), rt_->session, kMasterIdle},
                                                   o_.profile, address, cmd);
        if (!e.ok()) {
            ++rt_->counters.encode_errors;
            return;
        }
        tx_.commit(group ? group_ : slots_[k].info.station, e.length);
    }
}

std::vector<std::string> MasterNode::unacknowledged() const {
    std::vector<std::string> bad;
    for (const auto& s : slots_)
        if (s.command_result != 1) bad.push_back(s.info.name + (s.command_result < 0 ? " (no answer)" : " (rejected)"));
    return bad;
}

// Management replies: discovery, descriptor chunks, configure and state-command answers.
void MasterNode::on_management(const proto::MessageView& v, const drv::Address& source, std::int64_t now_ns) {
    MasterCounters& c = rt_ ? rt_->counters : startup_counters_;
    switch (v.header.type) {
        case MsgType::discovery_reply: {
            if (phase_ != MasterPhase::discovering) return;
            const auto d = proto::decode_discovery_reply(v);
            if (!d.ok()) { ++c.rejected_frames; return; }
            if (slot_of(source) != nullptr) return;  // answered an earlier attempt too
            ModuleSlot s;
            s.info.name.assign(d.value.body.name.data(), proto::fixed_text_length(d.value.body.name));
            s.info.serial.assign(d.value.body.serial.data(), proto::fixed_text_length(d.value.body.serial));
            s.info.station = source;
            s.info.bus_address = d.value.header.address;
            s.info.state_at_discovery = d.value.body.state;
            s.state = SlotState::discovered;
            slots_.push_back(std::move(s));
            return;
        }
        case MsgType::descriptor_read_reply: {
            ModuleSlot* s = slot_of(source);
            if (phase_ != MasterPhase::describing || s == nullptr || s->state != SlotState::discovered) return;
            const auto d = proto::decode_descriptor_read_reply(v);
            if (!d.ok()) { ++c.rejected_frames; return; }
            const auto offset = static_cast<std::uint32_t>(s->info.descriptor_text.size());
            if (d.value.body.offset != offset) { ++c.late_replies; return; }  // a retry's twin
            if (d.value.body.total_length > kMaxDescriptorBytes || (s->have_total && d.value.body.total_length != s->descriptor_total))
                return fail(1, "module " + label(s->info) + ": " + descriptor_size_problem(s->have_total, s->descriptor_total,
                                                                                         d.value.body.total_length));
            s->descriptor_total = d.value.body.total_length;
            s->have_total = true;
            s->info.descriptor_text.append(reinterpret_cast<const char*>(d.value.body.chunk.data()), d.value.body.chunk.size());
            s->pending = {};
            if (s->info.descriptor_text.size() >= s->descriptor_total) return finish_descriptor(*s, now_ns);
            if (d.value.body.chunk.empty())
                return fail(1, "module " + label(s->info) + ": empty descriptor chunk at offset " + std::to_string(offset));
            return request_chunk(*s, s->info, now_ns);
        }
        case MsgType::status_report: {
            ModuleSlot* s = slot_of(source);
            const auto d = proto::decode_status_report(v);
            if (!d.ok()) { ++c.rejected_frames; return; }
            if (s == nullptr) return;
            const auto& body = d.value.body;
            if (phase_ == MasterPhase::configuring && s->resetting && s->pending.open() &&
                body.reason == proto::ReportReason::state_command_reply) {
                if (body.result != proto::ReportResult::accepted)
                    return fail(1, "module " + label(s->info) + ": refused RESET (fault bits " +
                                       proto::fault_text(body.fault_bits) + " persist)");
                s->resetting = false;
                s->pending = {};
                return send_configure(*s, s->info, now_ns);
            }
            if (phase_ == MasterPhase::configuring && body.reason == proto::ReportReason::configure_reply &&
                s->state == SlotState::described && s->pending.open() && !s->resetting) {
                // Still enabled for a master that just died: its watchdog puts it in fault
                // within its watchdog time; RESET it then (the retries give it that time).
                if (body.result == proto::ReportResult::rejected_state &&
                    (body.state == proto::ModuleState::enabled || body.state == proto::ModuleState::fault) &&
                    s->pending.tries < std::max(1, o_.management_retries)) {
                    s->info.state_at_discovery = body.state;
                    return send_reset(*s, s->info, now_ns);
                }
                if (body.result != proto::ReportResult::accepted)
                    return fail(1, "module " + label(s->info) + ": rejected CONFIGURE (address " +
                                       std::to_string(s->info.address) + ", " +
                                       std::to_string(std::llround(o_.rate_hz)) + " Hz)");
                s->state = SlotState::configured;
                s->pending = {};
                if (std::all_of(slots_.begin(), slots_.end(),
                                [](const ModuleSlot& x) { return x.state == SlotState::configured; }))
                    phase_ = MasterPhase::ready;
                return;
            }
            if ((phase_ == MasterPhase::enabling || phase_ == MasterPhase::stopping) &&
                body.reason == proto::ReportReason::state_command_reply && s->command_result < 0) {
                s->command_result = body.result == proto::ReportResult::accepted ? 1 : 0;
                if (s->command_result == 1 && command_ == proto::StateCommandCode::enable) s->state = SlotState::enabled;
                if (s->command_result == 1 && command_ == proto::StateCommandCode::disable) s->state = SlotState::configured;
                if (std::all_of(slots_.begin(), slots_.end(), [](const ModuleSlot& x) { return x.command_result >= 0; }))
                    phase_deadline_ns_ = now_ns;  // everyone answered: close the transaction now
            }
            return;
        }
        default: return;
    }
}

// ---------------------------------------------------------------- events

NodeStep MasterNode::handle(std::span<const std::uint8_t> message, const drv::Address& source, std::int64_t now_ns) {
    tx_.clear();
    MasterCounters& c = rt_ ? rt_->counters : startup_counters_;
    ++c.frames;
    // The CRC and the header are checked once here; the typed decoders take the checked view.
    const auto v = proto::decode_message(message);
    if (!v.ok() || (o_.auth && !authentic(v.value, message, source, c))) {
        ++c.rejected_frames;
        if (phase_ == MasterPhase::running) ++rt_->rec.rejected_frames;
    } else if (phase_ == MasterPhase::running) {
        if (accept_reply(*rt_, v.value, source)) end_exchange(rt_->phase == CyclePhase::a, now_ns);
    } else if (phase_ == MasterPhase::held || phase_ == MasterPhase::resuming) {
        // Held: the cycle's A replies as always; everything else is recovery's.
        const auto t = v.value.header.type;
        if (t == MsgType::a_reply || t == MsgType::c_reply) {
            if (accept_reply(*rt_, v.value, source)) end_exchange(rt_->phase == CyclePhase::a, now_ns);
        } else {
            on_recovery(v.value, source, now_ns);
        }
    } else if (phase_ != MasterPhase::done && phase_ != MasterPhase::failed) {
        on_management(v.value, source, now_ns);
    }
    // No time-driven step here: a frame that was queued before a deadline the edge woke late
    // for still counts (the edge reads what is queued first, then calls tick).
    return step_result();
}

NodeStep MasterNode::tick(std::int64_t now_ns) {
    tx_.clear();
    advance(now_ns);
    return step_result();
}

void MasterNode::request_stop(int signal) noexcept {
    if (stop_signal_ == 0) stop_signal_ = signal;
}

void MasterNode::send_failed(const TxFrame& frame, drv::Status status) {
    MasterCounters& c = rt_ ? rt_->counters : startup_counters_;
    ++c.send_errors;
    if (cycling() || phase_ == MasterPhase::stopping || phase_ == MasterPhase::done) return;
    const auto v = proto::decode_message(frame.message());
    const char* what = "a frame";
    if (v.ok()) switch (v.value.header.type) {
            case MsgType::discovery_request: what = "DISCOVERY_REQUEST"; break;
            case MsgType::descriptor_read_request: what = "DESCRIPTOR_READ_REQUEST"; break;
            case MsgType::configure: what = "CONFIGURE"; break;
            case MsgType::state_command: what = "STATE_COMMAND"; break;
            default: break;
        }
    fail(1, std::string("sending ") + what + " failed: " + drv::to_string(status));
}

void MasterNode::end_exchange(bool a, std::int64_t now_ns) {
    const CycleOutcome out = a ? close_a(*rt_, now_ns, tx_) : close_c(*rt_, now_ns, tx_);
    if (rt_->phase == CyclePhase::idle) after_cycle(out, now_ns);
}

// Every module's cyclic step, then the next wake-up, a hold or the stop; the positions' states
// go into the next cycle's record (the live status).
void MasterNode::after_cycle(const CycleOutcome& out, std::int64_t now_ns) {
    step_after_cycle(out, now_ns);
    for (std::size_t k = 0; k < rt_->n; ++k) rt_->slot_state[k] = static_cast<std::uint8_t>(slots_[k].state);
}

void MasterNode::step_after_cycle(const CycleOutcome& out, std::int64_t now_ns) {
    MasterRuntime& m = *rt_;
    if (m.held) {
        // A module that goes silent while the arm is held is vacant too (it will be rediscovered).
        for (std::size_t k = 0; k < m.n; ++k)
            if (!slots_[k].vacant() && m.a_replies.consecutive(k) > m.hold_cycles)
            {
                MasterMessage why;
                why.format("no A reply for {} cycles while the arm was held", m.a_replies.consecutive(k));
                vacate(k, SlotState::lost, why, now_ns);
            }
    } else {
        for (std::size_t k = 0; k < m.n; ++k) {
            const std::uint32_t missed = std::max(m.a_replies.consecutive(k), m.c_replies.consecutive(k));
            slots_[k].state = step_cyclic(slots_[k].state, missed, m.hold_cycles);
        }
        if (out.stop == StopKind::fault && out.module >= 0)
            slots_[static_cast<std::size_t>(out.module)].state = SlotState::faulted;
        if (out.stop != StopKind::none) {
            // A following error is no missing module to wait for: the arm stops, whatever --on-loss.
            if (o_.on_loss == OnLoss::stop || out.stop == StopKind::following_error) return begin_stopping(out, now_ns);
            begin_hold(out, now_ns);  // and the cycles go on
        }
    }
    if (m.cycles_run >= m.max_cycles) {
        ended_held_ = m.held;
        return begin_stopping(m.held ? hold_reason_ : out, now_ns);
    }
    m.wake_ns += m.period_ns;
    // An overrun skips the periods already past instead of running cycles back to back.
    if (m.wake_ns <= now_ns) m.wake_ns += ((now_ns - m.wake_ns) / m.period_ns + 1) * m.period_ns;
}

void MasterNode::begin_stopping(const CycleOutcome& why, std::int64_t now_ns) {
    outcome_ = why;
    phase_ = MasterPhase::stopping;
    // Failure: STOP (zero torque, brakes); planned end: DISABLE (back to configured).
    send_state_command(why.stop == StopKind::none ? proto::StateCommandCode::disable : proto::StateCommandCode::stop, now_ns);
}

// Time-driven steps of the current phase; loops so that several expiries at once are all taken.
void MasterNode::advance(std::int64_t now_ns) {
    for (int guard = 0; guard < 4 * static_cast<int>(kMaxModules) + 8; ++guard) {
        if (next_deadline_ns() > now_ns) return;
        switch (phase_) {
            case MasterPhase::discovering: finish_discovery(now_ns); break;
            case MasterPhase::describing:
            case MasterPhase::configuring:
                for (auto& s : slots_) {
                    if (s.pending.deadline_ns > now_ns || phase_ == MasterPhase::failed) continue;
                    const bool describing = phase_ == MasterPhase::describing;
                    if (s.pending.tries >= std::max(1, o_.management_retries)) {
                        if (describing)
                            return fail(1, "module " + label(s.info) + ": no DESCRIPTOR_READ_REPLY for offset " +
                                               std::to_string(s.info.descriptor_text.size()) + " after " +
                                               std::to_string(o_.management_retries) + " tries");
                        return fail(1, "module " + label(s.info) + ": no reply to " + (s.resetting ? "RESET" : "CONFIGURE"));
                    }
                    if (describing)
                        request_chunk(s, s.info, now_ns);
                    else
                        s.resetting ? send_reset(s, s.info, now_ns) : send_configure(s, s.info, now_ns);
                }
                break;
            case MasterPhase::enabling: {
                const auto bad = unacknowledged();
                if (bad.empty()) {
                    phase_ = MasterPhase::running;
                    rt_->wake_ns = now_ns + rt_->period_ns;
                    break;
                }
                std::string names;
                for (const auto& b : bad) names += (names.empty() ? "" : ", ") + b;
                send_state_command(proto::StateCommandCode::stop, now_ns);
                fail(1, "ENABLE not accepted by: " + names);
                return;
            }
            case MasterPhase::held:
            case MasterPhase::resuming:
                if (cycle_deadline(*rt_) > now_ns) {
                    advance_recovery(now_ns);  // transactions, rediscovery, the resume's ENABLE
                    break;
                }
                [[fallthrough]];
            case MasterPhase::running: {
                MasterRuntime& m = *rt_;
                if (m.phase == CyclePhase::idle) {
                    if (stop_signal_ != 0) {
                        CycleOutcome o;
                        o.stop = StopKind::interrupted;
                        o.signal = stop_signal_;
                        begin_stopping(o, now_ns);
                        break;
                    }
                    begin_cycle(m, now_ns, tx_);
                } else {
                    end_exchange(m.phase == CyclePhase::a, now_ns);
                }
                break;
            }
            case MasterPhase::stopping: {
                const auto bad = unacknowledged();
                if (!bad.empty() && o_.verbose) {
                    std::string names;
                    for (const auto& b : bad) names += (names.empty() ? "" : ", ") + b;
                    say("{} not acknowledged by: {}", command_name(command_), names);
                }
                phase_ = MasterPhase::done;
                return;
            }
            case MasterPhase::ready:
            case MasterPhase::done:
            case MasterPhase::failed: return;
        }
    }
}

MasterMessage MasterNode::describe_text(const CycleOutcome& o) const noexcept {
    MasterMessage t;
    if (o.stop == StopKind::interrupted) {
        t.format("interrupted by signal {}", o.signal);
        return t;
    }
    if (o.stop == StopKind::none || o.module < 0) return t;
    const auto& mod = slots_[static_cast<std::size_t>(o.module)].info;
    t.format("module {} (address {})", mod.name, mod.address);
    if (o.stop == StopKind::following_error) {
        char text[96];
        std::snprintf(text, sizeof text, " following error %.3g rad beyond its limit %.3g rad (limits.following_error)",
                      o.error, rt_ ? rt_->following_error[static_cast<std::size_t>(o.module)] : 0.0);
        t.append(text);
    } else if (o.stop == StopKind::fault && o.fault_in_reply) {
        t.append(" is in fault: its reply says so (FAULT set or ENABLED clear) and no fault report arrived");
    } else if (o.stop == StopKind::fault) {
        t.format(" reported a fault (fault bits 0x{:08x}: {})", o.fault_bits, fault_names(o.fault_bits));
    } else {
        t.format(" lost: no {} reply for {} cycles", o.stop == StopKind::lost_a ? "A" : "C", o.count);
    }
    return t;
}

}  // namespace vdc::master
