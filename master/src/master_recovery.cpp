// MasterNode's recovery (docs/master.md, "Recovery"), as an EtherCAT master brings a slave that
// dropped out back to OP without being restarted:
//
//   running ──(a module lost or faulted, --on-loss hold)──→ held
//     every module STOPped (torque off, brakes on); each cycle is the A exchange only, so the
//     bus stays alive and the pose is measured; DISCOVERY every discovery window
//   held: a module answers for a vacant position (a spare, or the same module back)
//     → its descriptor is read → check_replacement (kinematics and limits must match)
//     → RESET if it is in fault → CONFIGURE into the running session → position configured
//   held, every position configured, and --auto-resume or the operator's resume
//     → resuming: ENABLE to all → running, the trajectory restarted at the measured pose
//       with a time warp that starts it at rest (resume_ramp.hpp)
//
// All of it runs on the edge's real-time thread and allocates nothing (fixed-size messages and
// events, descriptor buffers reserved at assembly), except the admission of a candidate: its
// descriptor parsed and compared, the baselines rebuilt. That allocates and is counted in
// management_allocations_ (docs/master.md, "Recovery").
#include <algorithm>
#include <cmath>

#include "vdcbus/master/control_cycle.hpp"
#include "vdcbus/master/master_node.hpp"
#include "vdcbus/master/replacement.hpp"
#include "vdcbus/master/startup.hpp"
#include "vdcbus/protocol/management.hpp"
#include "vdcbus/robot/robot_file.hpp"
#include "vdcbus/rt/allocation_guard.hpp"

namespace vdc::master {
namespace {
using proto::MsgType;

constexpr std::uint16_t kMasterIdle = 1;
constexpr std::int64_t kNever = std::numeric_limits<std::int64_t>::max();
std::int64_t after(std::int64_t now_ns, double seconds) { return now_ns + static_cast<std::int64_t>(seconds * 1e9); }

// "m2 (address 2)"
FixedText<64> position(const ModuleSlot& s) noexcept {
    FixedText<64> t;
    t.format("{} (address {})", s.info.name, s.info.address);
    return t;
}

// Back to no candidate, keeping the buffers reserved at assembly.
void clear_candidate(ModuleInfo& c) noexcept {
    c.name.clear();
    c.serial.clear();
    c.station = {};
    c.address = 0;
    c.bus_address = 0;
    c.descriptor_text.clear();
    c.descriptor = ModuleDescriptor{};
    c.state_at_discovery = proto::ModuleState::unconfigured;
}

// What the spare admission allocates, added to `total` (management_allocations_).
class ManagementAllocations {
public:
    explicit ManagementAllocations(std::uint64_t& total) noexcept : total_(total) {}
    ~ManagementAllocations() { total_ += guard_.allocations(); }
    ManagementAllocations(const ManagementAllocations&) = delete;
    ManagementAllocations& operator=(const ManagementAllocations&) = delete;

private:
    rt::AllocationGuard guard_;
    std::uint64_t& total_;
};

}  // namespace

const char* to_string(RecoveryKind k) {
    switch (k) {
        case RecoveryKind::hold: return "hold";
        case RecoveryKind::replacement_refused: return "replacement_refused";
        case RecoveryKind::replacement_accepted: return "replacement_accepted";
        case RecoveryKind::resumed: return "resumed";
    }
    return "?";
}

const char* to_string(OnLoss l) { return l == OnLoss::hold ? "hold" : "stop"; }

RecoveryEvent* MasterNode::record(RecoveryKind kind, int module, std::string_view reason, std::int64_t now_ns) noexcept {
    if (events_.size() >= kMaxEvents) {
        ++events_dropped_;
        return nullptr;
    }
    RecoveryEvent& e = events_.emplace_back();  // within the capacity reserved at construction
    e.kind = kind;
    e.t_ns = now_ns;
    e.cycle = rt_ ? rt_->cycles_run : 0;
    e.module = module;
    if (module >= 0) e.module_name = slots_[static_cast<std::size_t>(module)].info.name;
    e.reason = reason;
    return &e;
}

std::int64_t MasterNode::recovery_deadline_ns() const noexcept {
    std::int64_t d = rediscover_ns_;
    for (const auto& s : slots_)
        if (s.recovery != Recovery::none) d = std::min(d, s.pending.deadline_ns);
    if (phase_ == MasterPhase::resuming) d = std::min(d, phase_deadline_ns_);
    return d;
}

// ---------------------------------------------------------------- into the hold

void MasterNode::begin_hold(const CycleOutcome& why, std::int64_t now_ns) {
    MasterRuntime& m = *rt_;
    hold_reason_ = why;
    m.held = true;
    m.started = false;
    for (auto& s : slots_)
        if (!s.vacant()) s.state = SlotState::configured;  // what the STOP below makes of them
    const MasterMessage what = describe_text(why);
    record(RecoveryKind::hold, why.module, what, now_ns);
    FixedText<96> wait_for("the module back or a spare");
    if (why.module >= 0) {
        const ModuleInfo& lost = slots_[static_cast<std::size_t>(why.module)].info;
        wait_for.assign({});
        wait_for.format("{} back or a spare at address {}", lost.name, lost.address);
    }
    say("holding the arm: {}; every module stopped (torque off, brakes on), the bus kept alive; waiting for {}{}", what,
        wait_for, o_.auto_resume ? ", then resuming" : "; then resume with SIGUSR1");
    send_state_command(proto::StateCommandCode::stop, now_ns);
    phase_ = MasterPhase::held;
    rediscover_ns_ = after(now_ns, o_.discovery_window_s);  // the STOP first
}

void MasterNode::vacate(std::size_t k, SlotState why, std::string_view reason, std::int64_t now_ns) {
    ModuleSlot& s = slots_[k];
    if (s.vacant()) return;
    s.state = why;
    s.recovery = Recovery::none;
    s.pending = {};
    MasterMessage what;
    what.format("module {}: {}", position(s), reason);
    record(RecoveryKind::hold, static_cast<int>(k), what, now_ns);
    say("held arm: {}; the position is vacant", what);
    if (rediscover_ns_ == kNever) rediscover_ns_ = after(now_ns, o_.discovery_window_s);
}

// ---------------------------------------------------------------- offers

void MasterNode::on_recovery(const proto::MessageView& v, const drv::Address& source, std::int64_t now_ns) {
    MasterCounters& c = rt_->counters;
    switch (v.header.type) {
        case MsgType::discovery_reply: {
            const auto d = proto::decode_discovery_reply(v);
            if (!d.ok()) { ++c.rejected_frames; return; }
            return offer(d.value, source, now_ns);
        }
        case MsgType::descriptor_read_reply: {
            auto it = std::find_if(slots_.begin(), slots_.end(), [&](const ModuleSlot& s) {
                return s.recovery == Recovery::reading && s.spare.station == source;
            });
            if (it == slots_.end()) return;
            const auto d = proto::decode_descriptor_read_reply(v);
            if (!d.ok()) { ++c.rejected_frames; return; }
            ModuleSlot& s = *it;
            if (d.value.body.offset != s.spare.descriptor_text.size()) { ++c.late_replies; return; }
            const bool known = !s.spare.descriptor_text.empty();
            if (d.value.body.total_length > kMaxDescriptorBytes || (known && d.value.body.total_length != s.descriptor_total)) {
                const ManagementAllocations counted(management_allocations_);  // the refusal's text
                return refuse(s, descriptor_size_problem(known, s.descriptor_total, d.value.body.total_length), now_ns);
            }
            s.descriptor_total = d.value.body.total_length;
            s.spare.descriptor_text.append(reinterpret_cast<const char*>(d.value.body.chunk.data()), d.value.body.chunk.size());
            s.pending = {};
            if (s.spare.descriptor_text.size() >= s.descriptor_total) return spare_described(s, now_ns);
            if (d.value.body.chunk.empty()) return refuse(s, "empty descriptor chunk", now_ns);
            return request_chunk(s, s.spare, now_ns);
        }
        case MsgType::status_report: {
            const auto d = proto::decode_status_report(v);
            if (!d.ok()) { ++c.rejected_frames; return; }
            const auto& body = d.value.body;
            for (std::size_t k = 0; k < slots_.size(); ++k) {
                ModuleSlot& s = slots_[k];
                // The candidate's answers to RESET and CONFIGURE.
                if (s.recovery != Recovery::none && s.spare.station == source && s.pending.open()) {
                    if (s.recovery == Recovery::resetting && body.reason == proto::ReportReason::state_command_reply) {
                        if (body.result != proto::ReportResult::accepted) {
                            MasterMessage why;
                            why.format("it refused RESET (fault bits {})", fault_names(body.fault_bits));
                            return refuse(s, why, now_ns);
                        }
                        s.recovery = Recovery::configuring;
                        s.resetting = false;
                        s.pending = {};
                        return send_configure(s, s.spare, now_ns);
                    }
                    if (s.recovery == Recovery::configuring && body.reason == proto::ReportReason::configure_reply) {
                        if (body.result == proto::ReportResult::accepted) return spare_configured(s, now_ns);
                        // Still enabled or in fault for someone: RESET, then CONFIGURE again.
                        if (body.result == proto::ReportResult::rejected_state &&
                            (body.state == proto::ModuleState::enabled || body.state == proto::ModuleState::fault) &&
                            s.pending.tries < std::max(1, o_.management_retries)) {
                            s.recovery = Recovery::resetting;
                            s.spare.state_at_discovery = body.state;
                            return send_reset(s, s.spare, now_ns);
                        }
                        MasterMessage why;
                        why.format("it rejected CONFIGURE (address {})", s.info.address);
                        return refuse(s, why, now_ns);
                    }
                }
                if (s.vacant() || s.info.station != source) continue;
                // A module in place: its answer to the resume's ENABLE, or a fault.
                if (body.state == proto::ModuleState::fault || body.reason == proto::ReportReason::fault_raised) {
                    MasterMessage why;
                    why.format("reported a fault (fault bits {})", fault_names(body.fault_bits));
                    vacate(k, SlotState::faulted, why, now_ns);
                    if (phase_ == MasterPhase::resuming) phase_deadline_ns_ = now_ns;  // the resume fails now
                    return;
                }
                if (phase_ == MasterPhase::resuming && body.reason == proto::ReportReason::state_command_reply &&
                    s.command_result < 0) {
                    s.command_result = body.result == proto::ReportResult::accepted ? 1 : 0;
                    if (std::all_of(slots_.begin(), slots_.end(), [](const ModuleSlot& x) { return x.command_result >= 0; }))
                        phase_deadline_ns_ = now_ns;
                }
                return;
            }
            return;
        }
        default: return;
    }
}

// A DISCOVERY_REPLY while held: present modules answer too; a module that is not one of them
// is offered for a vacant position, the one of its name, else the only one vacant.
void MasterNode::offer(const proto::Management<proto::DiscoveryReply>& m, const drv::Address& source, std::int64_t now_ns) {
    const proto::DiscoveryReply& d = m.body;
    if (phase_ != MasterPhase::held) return;
    for (const auto& s : slots_)
        if (!s.vacant() && s.info.station == source) return;
    const std::string_view name(d.name.data(), proto::fixed_text_length(d.name));
    const std::string_view serial(d.serial.data(), proto::fixed_text_length(d.serial));
    for (const auto& r : refused_)
        if (r.station == source && r.serial == serial) return;  // refused once: not read again
    // Remembered within the capacity reserved at construction (beyond it, read again).
    auto remember = [&] {
        if (refused_.size() < refused_.capacity()) refused_.push_back({source, FixedText<kSerialBytes>(serial)});
    };
    ModuleSlot* target = nullptr;
    std::size_t vacant = 0;
    for (auto& s : slots_) {
        if (!s.vacant()) continue;
        ++vacant;
        if (s.info.name == name) target = &s;
    }
    if (target == nullptr && vacant == 1)
        target = &*std::find_if(slots_.begin(), slots_.end(), [](const ModuleSlot& s) { return s.vacant(); });
    if (target == nullptr) {
        if (vacant > 0) {
            say("module '{}' ({}, serial '{}') answered, but no vacant position is named so and {} are vacant: not taken",
                name, station_text(source), serial, vacant);
            remember();
        }
        return;
    }
    ModuleSlot& s = *target;
    if (s.recovery != Recovery::none) return;  // one offer at a time per position
    // On CAN a module answers only on its own node id: one set for another position cannot take this one.
    if (o_.bus == drv::BusKind::can && m.header.address != s.info.address) {
        say("module '{}' ({}, serial '{}') answered for position {}, but its CAN node id is {}: start its vdc-moduled "
            "with --node-id {} to take it",
            name, station_text(source), serial, position(s), m.header.address, s.info.address);
        remember();
        return;
    }
    clear_candidate(s.spare);
    s.spare.name.assign(name);  // within the reserved capacity: a protocol name is at most 32 bytes
    s.spare.serial.assign(serial);
    s.spare.station = source;
    s.spare.address = s.info.address;
    s.spare.bus_address = m.header.address;
    s.spare.state_at_discovery = d.state;
    s.descriptor_total = 0;
    s.spare_dynamics = false;
    s.pending = {};
    s.recovery = Recovery::reading;
    say("position {}: module '{}' ({}, serial '{}') answered; reading its descriptor", position(s), name,
        station_text(source), serial);
    request_chunk(s, s.spare, now_ns);
}

// The spare admission: the one part of the recovery that allocates (yaml-cpp's parse, the
// comparison's texts, a baseline controller rebuilt), once per offer; counted.
void MasterNode::spare_described(ModuleSlot& s, std::int64_t now_ns) {
    const ManagementAllocations counted(management_allocations_);
    try {
        s.spare.descriptor = parse_module_yaml(s.spare.descriptor_text, "descriptor of module " + label(s.spare));
    } catch (const std::exception& e) {
        return refuse(s, e.what(), now_ns);
    }
    const ReplacementVerdict v = check_replacement(s.info.descriptor, s.spare.descriptor);
    if (!v.accepted()) {
        const FieldDifference& f = *v.refused_by;
        return refuse(s,
                      std::string(to_string(f.group)) + " differ at " + f.key + ": " + s.info.name + " had " + f.a +
                          ", the offered module has " + f.b,
                      now_ns, &f);
    }
    s.spare_dynamics = !v.dynamics_changed.empty();
    std::string note = s.spare.serial == s.info.serial ? "same serial '" + s.info.serial + "'"
                                                       : "serial '" + s.info.serial + "' → '" + s.spare.serial + "'";
    if (s.spare.name != s.info.name) note += ", named '" + s.spare.name + "'";
    if (!v.dynamics_changed.empty())
        note += "; its dynamics differ (" + v.dynamics_changed.front() +
                (v.dynamics_changed.size() > 1 ? " and " + std::to_string(v.dynamics_changed.size() - 1) + " more" : "") +
                "): they are its own nominal parameters";
    say("position {}: the offered module fits ({})", position(s), note);
    if (s.spare.state_at_discovery == proto::ModuleState::fault) {
        s.recovery = Recovery::resetting;
        return send_reset(s, s.spare, now_ns);
    }
    s.recovery = Recovery::configuring;
    send_configure(s, s.spare, now_ns);
}

void MasterNode::spare_configured(ModuleSlot& s, std::int64_t now_ns) {
    MasterRuntime& m = *rt_;
    const auto k = static_cast<std::size_t>(&s - slots_.data());
    const FixedText<kSerialBytes> before(s.info.serial);
    const bool itself = s.spare.station == s.info.station && s.spare.serial == s.info.serial;
    // The candidate takes the slot; the position keeps its name. Swapped, not copied: both
    // keep buffers of the reserved size.
    std::swap(s.info, s.spare);
    s.info.name.swap(s.spare.name);
    clear_candidate(s.spare);
    s.state = SlotState::configured;
    s.recovery = Recovery::none;
    s.resetting = false;
    s.pending = {};
    m.station[k] = s.info.station;
    // The misses counted while the position was vacant are not the new module's: without this
    // the next held cycle would find it silent for the whole vacancy and vacate it again.
    m.a_replies.forget_misses(k);
    m.c_replies.forget_misses(k);
    // The baselines compute with every module's dynamics: rebuild them with the new one.
    if (s.spare_dynamics && m.controller != Controller::vdc) {
        const ManagementAllocations counted(management_allocations_);
        std::vector<ModuleDescriptor> desc;
        for (const auto& x : slots_) desc.push_back(x.info.descriptor);
        const Vec3 gravity = o_.robot ? o_.robot->gravity : Vec3(0.0, 0.0, -9.81);
        const Pose base = o_.robot ? o_.robot->base_mount : Pose{};
        if (m.controller == Controller::pid) m.pid.emplace(o_.pid, desc);
        if (m.controller == Controller::ctc) m.ctc.emplace(o_.ctc, desc, base, gravity);
    }
    s.spare_dynamics = false;
    MasterMessage what;
    if (itself)
        what.format("module {} is back (serial '{}')", position(s), before);
    else
        what.format("module {} replaced: serial '{}' → '{}'", position(s), before, s.info.serial);
    what.append("; configured into the session");
    if (RecoveryEvent* e = record(RecoveryKind::replacement_accepted, static_cast<int>(k), what, now_ns)) {
        e->serial_before = before;
        e->serial_after = s.info.serial;
    }
    note(what);
    if (std::none_of(slots_.begin(), slots_.end(), [](const ModuleSlot& x) { return x.vacant(); })) {
        rediscover_ns_ = kNever;
        if (!o_.auto_resume) note("every position is filled: resume the arm with SIGUSR1");
    }
    maybe_resume(now_ns);
}

void MasterNode::refuse(ModuleSlot& s, std::string_view why, std::int64_t now_ns, const FieldDifference* field) {
    const auto k = static_cast<int>(&s - slots_.data());
    MasterMessage what;
    what.format("module '{}' ({}, serial '{}') refused for position {}: {}", s.spare.name, station_text(s.spare.station),
                s.spare.serial, position(s), why);
    if (RecoveryEvent* e = record(RecoveryKind::replacement_refused, k, what, now_ns)) {
        if (field) {
            e->field = field->key;
            e->expected = field->a;
            e->got = field->b;
        }
        e->serial_after = s.spare.serial;
    }
    say("{}; the arm stays held", what);
    if (refused_.size() < refused_.capacity()) refused_.push_back({s.spare.station, FixedText<kSerialBytes>(s.spare.serial)});
    clear_candidate(s.spare);
    s.recovery = Recovery::none;
    s.resetting = false;
    s.spare_dynamics = false;
    s.pending = {};
}

// ---------------------------------------------------------------- time-driven steps while held

void MasterNode::advance_recovery(std::int64_t now_ns) {
    for (auto& s : slots_) {
        if (s.recovery == Recovery::none || s.pending.deadline_ns > now_ns) continue;
        if (s.pending.tries >= std::max(1, o_.management_retries)) {
            // The candidate went quiet: drop the offer; the next rediscovery may offer it again.
            say("position {}: module '{}' stopped answering; offer dropped", position(s), s.spare.name);
            clear_candidate(s.spare);
            s.spare_dynamics = false;
            s.recovery = Recovery::none;
            s.resetting = false;
            s.pending = {};
            continue;
        }
        switch (s.recovery) {
            case Recovery::reading: request_chunk(s, s.spare, now_ns); break;
            case Recovery::resetting: send_reset(s, s.spare, now_ns); break;
            case Recovery::configuring: send_configure(s, s.spare, now_ns); break;
            case Recovery::none: break;
        }
    }
    if (rediscover_ns_ <= now_ns) {
        const bool any_vacant = std::any_of(slots_.begin(), slots_.end(), [](const ModuleSlot& s) { return s.vacant(); });
        rediscover_ns_ = any_vacant ? after(now_ns, o_.discovery_window_s) : kNever;
        if (any_vacant && phase_ == MasterPhase::held) {
            TxFrame* f = tx_.next();
            const auto e = f ? proto::encode_discovery_request(f->bytes, {0, 0, kMasterIdle}, o_.profile)
                             : proto::Encoded{};
            if (f && e.ok())
                tx_.commit(group_, e.length);
            else
                ++rt_->counters.encode_errors;
        }
    }
    if (phase_ == MasterPhase::resuming && phase_deadline_ns_ <= now_ns) finish_resume(now_ns);
}

// ---------------------------------------------------------------- resume

NodeStep MasterNode::request_resume(std::int64_t now_ns) {
    tx_.clear();
    if (phase_ != MasterPhase::held) {
        say("resume asked while {}: nothing to resume", to_string(phase_));
        return step_result();
    }
    for (const auto& s : slots_)
        if (s.vacant() || s.recovery != Recovery::none) {
            say("resume refused: position {} is {}", position(s), s.vacant() ? "vacant" : "being configured");
            return step_result();
        }
    resume_requested_ = true;
    maybe_resume(now_ns);
    return step_result();
}

void MasterNode::maybe_resume(std::int64_t now_ns) {
    if (phase_ != MasterPhase::held) return;
    for (const auto& s : slots_)
        if (s.vacant() || s.recovery != Recovery::none) return;
    if (!o_.auto_resume && !resume_requested_) return;
    resume_requested_ = false;
    note("resuming: ENABLE to every module");
    send_state_command(proto::StateCommandCode::enable, now_ns);
    phase_ = MasterPhase::resuming;
}

void MasterNode::finish_resume(std::int64_t now_ns) {
    MasterRuntime& m = *rt_;
    MasterMessage names;  // the modules that did not come back
    bool failed = false;
    for (std::size_t k = 0; k < slots_.size(); ++k) {
        if (!slots_[k].vacant() && slots_[k].command_result == 1) continue;
        names.format("{}{}", failed ? ", " : "", slots_[k].info.name);
        failed = true;
        if (!slots_[k].vacant())
            vacate(k, SlotState::faulted, slots_[k].command_result < 0 ? "no answer to ENABLE" : "did not accept ENABLE",
                   now_ns);
    }
    if (failed) {
        send_state_command(proto::StateCommandCode::stop, now_ns);
        phase_ = MasterPhase::held;
        say("resume failed ({}): the arm stays held", names);
        return;
    }
    // Running again. The trajectory restarts at the next cycle in which every module answers
    // A, at the measured pose, time-warped to start at rest; nothing of before the hold is
    // carried over (misses, the fault, the filters, the baselines' integrators).
    phase_ = MasterPhase::running;
    m.held = false;
    m.started = false;
    m.ramp_s = o_.resume_ramp_s;
    m.a_replies.forget_misses();
    m.c_replies.forget_misses();
    m.fault_module = -1;
    m.fault_bits = 0;
    m.fault_in_reply = false;
    for (std::size_t k = 0; k < m.n; ++k) m.qd_filter[k].reset();
    if (m.controller == Controller::pid) m.pid->reset();  // built with the modules' descriptors as they are
    for (auto& s : slots_) s.state = SlotState::enabled;
    rediscover_ns_ = kNever;
    record(RecoveryKind::resumed, -1, "every module enabled again; the trajectory restarts at the measured pose", now_ns);
    std::uint64_t held_since = m.cycles_run;
    for (auto it = events_.rbegin(); it != events_.rend(); ++it)
        if (it->kind == RecoveryKind::hold) held_since = it->cycle;
        else if (it->kind == RecoveryKind::resumed && it != events_.rbegin()) break;
    say("arm resumed after {} cycles held; the trajectory restarts at the measured pose", m.cycles_run - held_since);
}

}  // namespace vdc::master
