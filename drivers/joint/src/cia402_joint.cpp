#include "vdcbus/drivers/cia402_joint.hpp"

#include <linux/can.h>
#include <linux/can/error.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <spdlog/spdlog.h>

#include "vdcbus/canopen/can_port.hpp"
#include "vdcbus/canopen/cia402_pdo.hpp"
#include "vdcbus/canopen/cob_id.hpp"
#include "vdcbus/canopen/nmt.hpp"
#include "vdcbus/canopen/pdo_mapping.hpp"
#include "vdcbus/drivers/joint_error.hpp"
#include "vdcbus/drivers/joint_factory.hpp"
#include "vdcbus/rt/clock.hpp"

namespace vdc::drv {

namespace co = canopen;
namespace c4 = canopen::cia402;

namespace {

constexpr std::int64_t kMs = 1'000'000;
// Consecutive failed sends (a full or dead controller) that count as a lost link.
constexpr unsigned kFailedSendsLost = 3;
// Error-frame classes that mean the bus is not usable (others, e.g. a lost arbitration, are
// normal on a busy bus and only counted).
constexpr std::uint32_t kFatalBusErrors = CAN_ERR_BUSOFF | CAN_ERR_TX_TIMEOUT | CAN_ERR_ACK | CAN_ERR_CRTL;
// Frames taken per poll: a cycle brings a few (two TPDOs, a heartbeat, an EMCY), but the first
// poll after the daemon's start (it configures every drive before its cycle runs) finds every
// heartbeat since, and all of them must go or the newest is not seen. Bounded by what a classic-CAN socket buffer holds (a few
// hundred frames), so a babbling node cannot hold the cycle for long: at 1 Mbit/s it brings at
// most ~8 frames per millisecond.
constexpr int kMaxFramesPerPoll = 1024;

[[noreturn]] void fail(const Cia402Params& p, const std::string& what) {
    throw JointOpenError("cia402 node " + std::to_string(p.node) + " on " + p.interface + ": " + what);
}

unsigned parse_number(std::string_view text, const char* field, unsigned lo, unsigned hi) {
    unsigned v = 0;
    const auto r = std::from_chars(text.data(), text.data() + text.size(), v);
    if (text.empty() || r.ec != std::errc() || r.ptr != text.data() + text.size() || v < lo || v > hi)
        throw JointUriError("cia402: " + std::string(field) + " '" + std::string(text) + "' must be an integer " +
                            std::to_string(lo) + ".." + std::to_string(hi));
    return v;
}

std::vector<std::string_view> split(std::string_view s, char sep) {
    std::vector<std::string_view> out;
    std::size_t start = 0;
    for (;;) {
        const std::size_t at = s.find(sep, start);
        out.push_back(s.substr(start, at == std::string_view::npos ? std::string_view::npos : at - start));
        if (at == std::string_view::npos) return out;
        start = at + 1;
    }
}

}  // namespace

Cia402Params parse_cia402_args(std::string_view args) {
    const auto parts = split(args, ':');
    if (parts.size() < 2 || parts[0].empty())
        throw JointUriError("cia402: needs the CAN interface and the node id (cia402:IFACE:NODE_ID, e.g. cia402:can0:5)");
    Cia402Params p;
    if (parts[0].size() > 15)
        throw JointUriError("cia402: interface name '" + std::string(parts[0]) + "' is longer than 15 characters");
    p.interface = std::string(parts[0]);
    p.node = static_cast<std::uint8_t>(parse_number(parts[1], "node id", 1, co::kMaxNodeId));
    for (std::size_t i = 2; i < parts.size(); ++i) {
        const std::size_t eq = parts[i].find('=');
        const std::string_view key = parts[i].substr(0, eq);
        const std::string_view value = eq == std::string_view::npos ? std::string_view{} : parts[i].substr(eq + 1);
        if (key == "heartbeat_timeout_ms")
            p.heartbeat_timeout_ns = parse_number(value, "heartbeat_timeout_ms", 1, 60000) * kMs;
        else if (key == "heartbeat_ms")
            p.heartbeat_producer_ms = static_cast<std::uint16_t>(parse_number(value, "heartbeat_ms", 1, 65535));
        else if (key == "boot_timeout_ms")
            p.boot_timeout_ns = parse_number(value, "boot_timeout_ms", 1, 600000) * kMs;
        else if (key == "sdo_timeout_ms")
            p.sdo_timeout_ns = parse_number(value, "sdo_timeout_ms", 1, 60000) * kMs;
        else if (key == "enable_timeout_ms")
            p.enable_timeout_ns = parse_number(value, "enable_timeout_ms", 1, 600000) * kMs;
        else if (key == "sync_lead_us")
            p.sync_lead_ns = static_cast<std::int64_t>(parse_number(value, "sync_lead_us", 1, 1000000)) * 1000;
        else
            throw JointUriError("cia402: unknown option '" + std::string(parts[i]) +
                                "' (allowed: heartbeat_timeout_ms=N, heartbeat_ms=N, boot_timeout_ms=N, "
                                "sdo_timeout_ms=N, enable_timeout_ms=N, sync_lead_us=N)");
    }
    if (p.heartbeat_producer_ms * kMs >= p.heartbeat_timeout_ns)
        throw JointUriError("cia402: heartbeat_ms (" + std::to_string(p.heartbeat_producer_ms) +
                            ") must be below heartbeat_timeout_ms (" + std::to_string(p.heartbeat_timeout_ns / kMs) +
                            ")");
    return p;
}

co::Cia402Scaling to_cia402_scaling(const DriveScaling& s) noexcept {
    return {s.counts_per_revolution, s.gear_ratio, s.position_offset, s.direction, s.rated_torque};
}

FaultBits Cia402Joint::fault_bits_of_emcy(std::uint16_t code) noexcept {
    if (code == co::emcy_code::error_reset) return fault::none;
    switch (code & 0xFF00) {
        case 0x7300: return fault::encoder;           // sensor (0x7305: incremental sensor 1)
        case 0x8100:                                  // communication (heartbeat, CAN overrun, ...)
        case 0x8200: return fault::communication;     // protocol (PDO length)
        case 0x8300: return fault::over_current;      // torque control (0x8311 excess torque)
        default: break;
    }
    if (code == co::emcy_code::reference_limit) return fault::position_limit;
    switch (code & 0xF000) {
        case 0x2000: return fault::over_current;
        case 0x4000: return fault::over_temperature;
        default: return fault::drive_internal;
    }
}

Cia402Joint::Cia402Joint(const Cia402Params& params)
    : Cia402Joint(
          [&]() -> std::unique_ptr<Transport> {
              try {
                  return std::make_unique<CanTransport>(
                      co::classic_can_config(params.interface, co::host_filters(params.node)));
              } catch (const std::exception& e) {
                  fail(params, e.what());
              }
          }(),
          params) {}

Cia402Joint::Cia402Joint(std::unique_ptr<Transport> transport, const Cia402Params& params)
    : p_(params),
      t_(std::move(transport)),
      seq_(c4::SequencerOptions{params.enable_timeout_ns, params.fault_reset_hold_ns, 3}),
      hb_(params.node, params.heartbeat_timeout_ns) {
    if (!co::valid_node_id(p_.node)) fail(p_, "node id must be 1..127");
    can_ = dynamic_cast<CanTransport*>(t_.get());
    configure();
}

Cia402Joint::~Cia402Joint() {
    if (!operational_) return;
    disable();
    send(co::nmt_frame(co::NmtCommand::enter_pre_operational, p_.node));
}

void Cia402Joint::configure() {
    t_->drain();
    const auto other = [this](const co::Frame& f, MonoNs stamp) { on_frame(f, stamp); };

    // NMT reset communication: the drive's communication objects to their defaults, a boot-up.
    send(co::nmt_frame(co::NmtCommand::reset_communication, p_.node));
    const std::int64_t boot_deadline = rt::now_ns() + p_.boot_timeout_ns;
    for (bool booted = false; !booted;) {
        co::Frame f;
        MonoNs stamp = 0;
        const Status s = co::receive_frame(*t_, boot_deadline, f, &stamp);
        if (s == Status::timed_out) {
            char what[160];
            std::snprintf(what, sizeof what,
                          "no boot-up message (0x%03X) within %lld ms after NMT reset communication: is the drive "
                          "powered, on this bus (1 Mbit/s) and node %u?",
                          co::cob::heartbeat(p_.node), static_cast<long long>(p_.boot_timeout_ns / kMs), p_.node);
            fail(p_, what);
        }
        if (s != Status::ok) fail(p_, std::string("receive failed: ") + to_string(s));
        booted = f.id == co::cob::heartbeat(p_.node) && co::parse_heartbeat(f) == co::NmtState::boot_up;
        if (!booted) on_frame(f, stamp);
    }

    co::BlockingSdo sdo(*t_, p_.node, p_.sdo_timeout_ns);
    sdo.on_other = other;
    try {
        const std::uint32_t type = sdo.read_u32(0x1000, 0);
        if ((type & 0xFFFF) != c4::profile_number) {
            char b[64];
            std::snprintf(b, sizeof b, "device type 0x%08X is not a CiA 402 drive (profile %u)", type, type & 0xFFFF);
            fail(p_, b);
        }
        try {
            device_name_ = sdo.read_string(0x1008, 0);
        } catch (const co::SdoError&) {
            device_name_ = "(no 0x1008)";  // optional in CiA 301
        }
        sdo.write(c4::obj::modes_of_operation, 0, static_cast<std::uint8_t>(c4::mode_cyclic_synchronous_torque), 1);
        std::int32_t mode = 0;
        for (int i = 0; i < 20; ++i) {  // a drive may take a few ms to switch modes
            mode = sdo.read_i8(c4::obj::modes_display, 0);
            if (mode == c4::mode_cyclic_synchronous_torque) break;
            rt::sleep_until_ns(rt::now_ns() + 5 * kMs);
        }
        if (mode != c4::mode_cyclic_synchronous_torque)
            fail(p_, "0x6061 shows mode " + std::to_string(mode) + " after 0x6060 = 10 (cyclic synchronous torque)");

        const double rated = sdo.read_u32(c4::obj::motor_rated_torque, 0) / 1000.0;
        if (p_.scaling.rated_torque == 0) {
            p_.scaling.rated_torque = rated;
        } else if (std::abs(rated - p_.scaling.rated_torque) > 1e-3 * p_.scaling.rated_torque) {
            spdlog::warn("cia402 node {} on {}: the robot file's rated torque {} N·m differs from the drive's 0x6076 = "
                         "{} N·m; using the robot file's",
                         p_.node, p_.interface, p_.scaling.rated_torque, rated);
        }
        if (p_.scaling.counts_per_revolution == 0) {
            std::uint32_t increments = 0, revolutions = 0;
            try {
                increments = sdo.read_u32(c4::obj::encoder_resolution, 1);
                revolutions = sdo.read_u32(c4::obj::encoder_resolution, 2);
            } catch (const co::SdoError& e) {
                fail(p_, std::string("the robot file gives no counts_per_revolution and the drive's 0x608F cannot be "
                                     "read: ") + e.what());
            }
            if (increments == 0 || revolutions == 0) fail(p_, "0x608F encoder resolution is 0");
            p_.scaling.counts_per_revolution = static_cast<double>(increments) / revolutions;
        }
        if (const std::string bad = co::check_scaling(p_.scaling); !bad.empty()) fail(p_, "scaling: " + bad);
        try {  // 0x6091 is optional; a drive that has it can tell a wrong gear ratio in the file
            const std::uint32_t motor = sdo.read_u32(c4::obj::gear_ratio, 1);
            const std::uint32_t shaft = sdo.read_u32(c4::obj::gear_ratio, 2);
            const double g = shaft ? static_cast<double>(motor) / shaft : 0.0;
            if (g > 0 && std::abs(g - p_.scaling.gear_ratio) > 1e-6 * g)
                spdlog::warn("cia402 node {} on {}: the robot file's gear_ratio {} differs from the drive's 0x6091 = "
                             "{}/{}; using the robot file's",
                             p_.node, p_.interface, p_.scaling.gear_ratio, motor, shaft);
        } catch (const co::SdoError&) {
        }
        try {
            max_torque_ = static_cast<std::uint16_t>(sdo.read_u32(c4::obj::max_torque, 0));
        } catch (const co::SdoError&) {
            max_torque_ = 0;  // optional: the drive limits on its own
        }

        // PDOs: the three this driver uses, every other one off.
        for (unsigned n = 2; n <= 4; ++n) {
            const auto w = co::pdo_disable_write(co::PdoDirection::rpdo, n, p_.node);
            sdo.write(w.index, w.sub, w.value, w.size);
        }
        for (unsigned n = 3; n <= 4; ++n) {
            const auto w = co::pdo_disable_write(co::PdoDirection::tpdo, n, p_.node);
            sdo.write(w.index, w.sub, w.value, w.size);
        }
        for (const co::PdoConfig& cfg : {c4::rpdo1_config(p_.node), c4::tpdo1_config(p_.node), c4::tpdo2_config(p_.node)})
            for (const co::SdoWrite& w : co::pdo_config_writes(cfg)) sdo.write(w.index, w.sub, w.value, w.size);

        sdo.write(0x1017, 0, p_.heartbeat_producer_ms, 2);
        statusword_ = static_cast<std::uint16_t>(sdo.read_u32(c4::obj::statusword, 0));
    } catch (const co::SdoError& e) {
        fail(p_, e.what());
    }

    send(co::nmt_frame(co::NmtCommand::start, p_.node));
    const std::int64_t started = rt::now_ns();
    hb_.start(started);
    // The first heartbeat after the start says the drive is operational.
    const std::int64_t hb_deadline = started + std::max<std::int64_t>(p_.heartbeat_timeout_ns, 3 * p_.heartbeat_producer_ms * kMs);
    // Frames handled until done(), or the open fails with timeout_text() at the deadline.
    const auto await = [this](std::int64_t deadline, const auto& done, const auto& timeout_text) {
        while (!done()) {
            co::Frame f;
            MonoNs stamp = 0;
            const Status s = co::receive_frame(*t_, deadline, f, &stamp);
            if (s == Status::timed_out) fail(p_, timeout_text());
            if (s != Status::ok) fail(p_, std::string("receive failed: ") + to_string(s));
            on_frame(f, stamp);
        }
    };
    await(
        hb_deadline,
        [&] { return hb_.count() > 0 && hb_.state() == co::NmtState::operational && hb_.last_ns() >= started; },
        [&] {
            return "no operational heartbeat within " + std::to_string((hb_deadline - started) / kMs) +
                   " ms after NMT start (last state: " + co::to_string(hb_.state()) + ")";
        });
    hb_.start(rt::now_ns());
    operational_ = true;
    // One SYNC now and its TPDO1 awaited: a module reads its joint before its first cycle
    // (configure), and without a sample that read fails and faults the module.
    send_cycle(rt::now_ns());
    await(rt::now_ns() + p_.sdo_timeout_ns, [&] { return sample_ != 0; },
          [] { return std::string("no TPDO1 answered the first SYNC"); });
    spdlog::info("cia402 node {} on {}: '{}', {} increments/rev, gear {}, rated torque {} N·m, direction {}, offset {} "
                 "rad, max torque {} per mille; heartbeat {} ms, lost after {} ms; drive {}",
                 p_.node, p_.interface, device_name_, p_.scaling.counts_per_revolution, p_.scaling.gear_ratio,
                 p_.scaling.rated_torque, p_.scaling.direction, p_.scaling.position_offset, max_torque_,
                 p_.heartbeat_producer_ms, p_.heartbeat_timeout_ns / kMs, c4::to_string(drive_state()));
}

void Cia402Joint::send(const co::Frame& f) noexcept {
    if (co::send_frame(*t_, f) == Status::ok) {
        failed_sends_in_row_ = 0;
        return;
    }
    ++c_.send_errors;
    ++failed_sends_in_row_;
}

void Cia402Joint::on_frame(const co::Frame& f, std::int64_t now) noexcept {
    if (hb_.on_frame(f, now)) {
        ++c_.heartbeats;
        return;
    }
    if (f.id == co::cob::tpdo(1, p_.node)) {
        if (const auto p = c4::decode_tpdo1(f)) {
            statusword_ = p->statusword;
            position_ = p->position;
            ++sample_;
            ++c_.tpdo1;
        }
    } else if (f.id == co::cob::tpdo(2, p_.node)) {
        if (const auto p = c4::decode_tpdo2(f)) {
            velocity_ = p->velocity;
            torque_actual_ = p->torque;
            velocity_sample_ = sample_;  // TPDO2 follows TPDO1 of the same SYNC
            ++c_.tpdo2;
        }
    } else if (f.id == co::cob::emcy(p_.node)) {
        if (const auto e = co::decode_emcy(f)) {
            ++c_.emcys;
            last_emcy_ = *e;
            if (const FaultBits b = fault_bits_of_emcy(e->error_code); b != fault::none) {
                latched_ |= b;
                drive_fault_bits_ = b;
            }
        }
    } else {
        ++c_.other_frames;
    }
}

void Cia402Joint::poll_rx() noexcept {
    const std::int64_t now = rt::now_ns();
    // A gap in our own listening (this computer stalled) is no evidence about the drive: its
    // heartbeats are judged again only after listening for long enough to hear the next one.
    if (now - last_poll_ns_ > p_.heartbeat_timeout_ns / 2) listening_since_ns_ = now;
    last_poll_ns_ = now;
    for (int i = 0; i < kMaxFramesPerPoll; ++i) {
        co::Frame f;
        MonoNs stamp = 0;
        if (co::try_receive_frame(*t_, f, &stamp) != Status::ok) break;
        // How long frames waited in the socket (kernel stamp to now): a cycle's worth normally.
        if (now - stamp > c_.max_frame_wait_ns) c_.max_frame_wait_ns = now - stamp;
        if (stamp - now > c_.max_frame_wait_ns_negative) c_.max_frame_wait_ns_negative = stamp - now;
        on_frame(f, stamp);
    }
}

void Cia402Joint::check_bus_errors() noexcept {
    if (!can_) return;
    const CanBusErrors& e = can_->bus_errors();
    if (e.error_frames == seen_error_frames_) return;
    seen_error_frames_ = e.error_frames;
    c_.bus_error_frames = e.error_frames;
    if (e.last_class & kFatalBusErrors) latched_ |= fault::communication;
}

bool Cia402Joint::heartbeat_lost(std::int64_t now) const noexcept {
    return operational_ && hb_.timed_out(now) &&
           now - listening_since_ns_ >= 2 * static_cast<std::int64_t>(p_.heartbeat_producer_ms) * kMs;
}

const char* Cia402Joint::link_loss_cause(std::int64_t now) const noexcept {
    if (heartbeat_lost(now)) return "heartbeat lost";
    if (operational_ && hb_.state() != co::NmtState::operational) return "drive left NMT operational";
    if (failed_sends_in_row_ >= kFailedSendsLost) return "sends failing";
    return nullptr;
}

FaultBits Cia402Joint::live_faults(std::int64_t now) const noexcept {
    FaultBits f = fault::none;
    if (const char* cause = link_loss_cause(now)) {
        f |= fault::communication;
        if (first_link_loss_ == nullptr) {  // kept for diagnostics(): the first is the one that mattered
            first_link_loss_ = cause;
            first_link_loss_ns_ = now;
            first_link_loss_silence_ns_ = now - hb_.last_ns();
            first_link_loss_listening_ns_ = now - listening_since_ns_;
        }
    }
    const c4::State s = drive_state();
    if ((s == c4::State::fault || s == c4::State::fault_reaction_active) && !reset_in_progress_) f |= drive_fault_bits_;
    return f;
}

void Cia402Joint::send_rpdo1(std::uint16_t cw) noexcept {
    send(c4::encode(p_.node, c4::Rpdo1{cw, enable_requested_ ? target_ : std::int16_t{0}}));
    last_controlword_sent_ = cw;
    ++c_.rpdos;
}

void Cia402Joint::send_rpdo(std::int64_t now) noexcept {
    // The freshest statusword for the sequencer. With a period, read() at A took the SYNC's
    // TPDOs (the drive sends none until the next SYNC): another receive here finds nothing.
    if (period_ns_ == 0 && !drained_by_daemon()) poll_rx();
    send_rpdo1(seq_.exec(statusword_, halt_, now));
}

void Cia402Joint::send_cycle(std::int64_t now) noexcept {
    send_rpdo(now);
    send(co::make_frame(co::cob::sync, {}));
    ++c_.syncs;
    synced_this_cycle_ = true;
}

void Cia402Joint::send_now(std::int64_t now) noexcept {
    if (period_ns_ > 0)
        send_rpdo(now);  // event-driven: acts on arrival
    else
        send_cycle(now);
}

bool Cia402Joint::read(JointReading& out) noexcept {
    const std::int64_t now = rt::now_ns();
    ++c_.cycles;
    if (!drained_by_daemon()) poll_rx();  // else the daemon's poll(true) took what came
    check_bus_errors();

    const c4::State s = drive_state();
    const bool drive_fault = s == c4::State::fault || s == c4::State::fault_reaction_active;
    if (reset_in_progress_ && !seq_.fault_reset_pending() && (!drive_fault || seq_.fault_reset_failed())) {
        reset_in_progress_ = false;  // done (or given up: the fault shows again)
        if (!drive_fault) drive_fault_bits_ = fault::drive_internal;
    }
    if (drive_fault && enable_requested_ && !reset_in_progress_) {
        enable_requested_ = false;  // a fault ends the enable: the daemon enables again after a reset
        seq_.request(c4::Target::disabled, now);
    }
    if (enable_requested_ && seq_.progress() == c4::Progress::timed_out) {
        latched_ |= fault::drive_internal;
        enable_requested_ = false;
        seq_.request(c4::Target::disabled, now);
    }
    latched_ |= live_faults(now);  // a drive fault under reset is not live: not latched either

    if (period_ns_ > 0) {
        // A is here: the next SYNC goes the lead before the next A is due, so the sample it
        // brings is that young when the next A reads it (and it is never later than a period).
        next_sync_ns_ = now + period_ns_ - sync_lead_ns();
        commanded_this_cycle_ = false;
    } else {
        // One SYNC per cycle: a cycle that ended without a command gets its SYNC now (late,
        // but the drive keeps sampling); the cycle starting here still sends its own with its
        // command.
        const bool ending_had_sync = synced_this_cycle_;
        if (operational_ && !ending_had_sync) {
            send_cycle(now);
            ++c_.keepalive_syncs;
        }
        synced_this_cycle_ = false;
    }

    if (sample_ == 0 || heartbeat_lost(now)) return false;
    if (sample_ == last_read_sample_ && period_ns_ > 0 && operational_) ++c_.repeated_samples;
    last_read_sample_ = sample_;
    out.position = co::position_rad(p_.scaling, position_);
    out.has_velocity = velocity_sample_ == sample_;
    out.velocity = out.has_velocity ? co::velocity_rad_s(p_.scaling, velocity_) : 0.0;
    out.sample = sample_;
    return true;
}

bool Cia402Joint::command_torque(double torque) noexcept {
    if (!enable_requested_ || !operational_ || (faults() & ~fault::missed_command) != fault::none) return false;
    std::int16_t t = co::torque_per_mille(p_.scaling, torque);
    if (max_torque_ != 0) t = static_cast<std::int16_t>(std::clamp<int>(t, -max_torque_, max_torque_));
    target_ = t;
    if (period_ns_ > 0) {
        send_rpdo(rt::now_ns());  // event-driven: the drive applies it now; the SYNC comes later
        commanded_this_cycle_ = true;
    } else if (!synced_this_cycle_) {
        send_cycle(rt::now_ns());
    } else {
        // This cycle's SYNC is gone (a second command, or after disable()): the RPDO waits
        // for the next one.
        send_rpdo1(seq_.last_controlword());
    }
    return true;
}

bool Cia402Joint::enable() noexcept {
    if (!operational_ || (faults() & ~fault::missed_command) != fault::none) return false;
    enable_requested_ = true;
    target_ = 0;
    seq_.request(c4::Target::operation_enabled, rt::now_ns());
    return true;
}

void Cia402Joint::disable() noexcept {
    enable_requested_ = false;
    target_ = 0;
    seq_.request(c4::Target::disabled, rt::now_ns());
    if (operational_) send_now(rt::now_ns());  // at once, not at the next cycle
}

void Cia402Joint::quick_stop() noexcept {
    enable_requested_ = false;
    target_ = 0;
    seq_.request(c4::Target::quick_stop, rt::now_ns());
    if (operational_) send_now(rt::now_ns());
}

void Cia402Joint::set_brake(bool engaged) noexcept {
    const bool releasing = halt_ && !engaged;
    halt_ = engaged;
    // The daemon lets the brake go right after the first torque command of an enable, whose
    // RPDO1 (and SYNC, without a period) has just gone with halt still set: send it again
    // without, so that torque acts in this cycle, not one period later (once per enable).
    if (releasing && (period_ns_ > 0 ? commanded_this_cycle_ : synced_this_cycle_) && operational_ && enable_requested_) {
        send_now(rt::now_ns());
        ++c_.brake_release_resends;
    }
}

FaultBits Cia402Joint::faults() const noexcept { return latched_ | live_faults(rt::now_ns()); }

// A daemon that watches wait_fd() calls this when the socket is readable (only while no
// period is known: wait_fd()): the frames are taken as they come. Called at every other
// wake-up too: outside the cycle (configured, no cycles yet; held) the heartbeats would
// otherwise pile up unread, and the first faults() after an idle spell see a heartbeat loss.
// With a period, the socket is drained here at the SYNC (what came since A: heartbeats, an
// EMCY) and by read() at A (the SYNC's TPDOs): two receives a cycle, no wake-up per frame.
void Cia402Joint::poll(bool readable) noexcept {
    const std::int64_t now = rt::now_ns();
    const bool sync_due = period_ns_ > 0 && operational_ && now >= next_sync_ns_;
    if (readable) polled_on_readable_ = true;
    if (readable || sync_due || now - last_poll_ns_ >= static_cast<std::int64_t>(p_.heartbeat_producer_ms) * kMs / 2)
        poll_rx();
    if (sync_due) {
        // The scheduled SYNC, with an RPDO1 first only when the power sequencer moved on (a
        // torque went at D already; an unchanged RPDO would act again for nothing).
        const std::uint16_t cw = seq_.exec(statusword_, halt_, now);
        if (cw != last_controlword_sent_) send_rpdo1(cw);
        send(co::make_frame(co::cob::sync, {}));
        ++c_.syncs;
        // Until the next A re-anchors it, one period on (at once again if we fell far behind).
        next_sync_ns_ = std::max(next_sync_ns_ + period_ns_, now + period_ns_ / 2);
    }
}

void Cia402Joint::set_cycle_period(std::int64_t period_ns) noexcept {
    period_ns_ = period_ns > 0 ? period_ns : 0;
    next_sync_ns_ = period_ns_ > 0 ? rt::now_ns() + period_ns_ : kNever;
}

std::int64_t Cia402Joint::next_poll_ns() const noexcept {
    return period_ns_ > 0 && operational_ ? next_sync_ns_ : kNever;
}

std::int64_t Cia402Joint::sync_lead_ns() const noexcept {
    const std::int64_t lead = p_.sync_lead_ns > 0 ? p_.sync_lead_ns : period_ns_ / 4;
    return std::min(lead, period_ns_ / 2);  // at most half a period: the A-to-D part stays clear
}

std::string Cia402Joint::diagnostics() const {
    const std::int64_t now = rt::now_ns();
    const Counters tc = t_->counters();
    char line[768];
    std::snprintf(line, sizeof line,
                  "cia402 node %u on %s: %s, NMT %s; cycles %llu, SYNCs %llu (keep-alive %llu), RPDOs %llu, TPDO1 %llu, "
                  "TPDO2 %llu, heartbeats %llu (last %.1f ms ago), EMCYs %llu (last 0x%04X), send errors %llu, "
                  "bus error frames %llu, fault resets %llu, samples read twice %llu, longest wait in the socket %.1f ms (stamps ahead %.1f ms), socket overflows %llu; "
                  "link first lost: %s",
                  static_cast<unsigned>(p_.node), p_.interface.c_str(), c4::to_string(drive_state()),
                  co::to_string(hb_.state()), static_cast<unsigned long long>(c_.cycles),
                  static_cast<unsigned long long>(c_.syncs), static_cast<unsigned long long>(c_.keepalive_syncs),
                  static_cast<unsigned long long>(c_.rpdos), static_cast<unsigned long long>(c_.tpdo1),
                  static_cast<unsigned long long>(c_.tpdo2), static_cast<unsigned long long>(c_.heartbeats),
                  (now - hb_.last_ns()) * 1e-6, static_cast<unsigned long long>(c_.emcys),
                  static_cast<unsigned>(last_emcy_.error_code), static_cast<unsigned long long>(c_.send_errors),
                  static_cast<unsigned long long>(c_.bus_error_frames), static_cast<unsigned long long>(c_.fault_resets),
                  static_cast<unsigned long long>(c_.repeated_samples), c_.max_frame_wait_ns * 1e-6, c_.max_frame_wait_ns_negative * 1e-6,
                  static_cast<unsigned long long>(tc.rx_queue_overflows), first_link_loss_ == nullptr
                      ? "never"
                      : (std::string(first_link_loss_) + " (" + std::to_string((now - first_link_loss_ns_) / kMs) +
                         " ms before this report; no heartbeat for " + std::to_string(first_link_loss_silence_ns_ / kMs) +
                         " ms, listening for " + std::to_string(first_link_loss_listening_ns_ / kMs) + " ms)")
                            .c_str());
    return line;
}

void Cia402Joint::clear_faults() noexcept {
    latched_ = fault::none;
    failed_sends_in_row_ = 0;
    const c4::State s = drive_state();
    if (s == c4::State::fault || s == c4::State::fault_reaction_active) {
        seq_.request_fault_reset(rt::now_ns());
        reset_in_progress_ = true;
        ++c_.fault_resets;
    }
}

namespace {

std::unique_ptr<JointHardware> make_cia402_joint(std::string_view args, const JointContext& context) {
    Cia402Params p = parse_cia402_args(args);
    p.scaling = to_cia402_scaling(context.descriptor.drive.scaling);
    return std::make_unique<Cia402Joint>(p);  // JointOpenError when the drive cannot be configured
}

[[maybe_unused]] const bool registered = register_joint_scheme("cia402", &make_cia402_joint);

}  // namespace

}  // namespace vdc::drv
