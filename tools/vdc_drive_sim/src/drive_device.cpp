#include "drive_device.hpp"

#include <algorithm>
#include <cmath>

#include "drive_dictionary.hpp"
#include "vdcbus/canopen/cia402.hpp"
#include "vdcbus/canopen/cob_id.hpp"
#include "vdcbus/canopen/device_pdo.hpp"
#include "vdcbus/canopen/emcy.hpp"

namespace vdc::drive_sim {

using namespace canopen;
namespace obj = cia402::obj;
using cia402::State;

DriveDevice::DriveDevice(const DriveConfig& config, JointModel& joint)
    : cfg_(config), joint_(joint), od_(make_drive_dictionary(config)), sdo_(od_, config.node), nmt_(config.node) {
    od_.set_write_hook([this](const ObjectEntry& e, std::span<const std::uint8_t> d) { return on_write(e, d); });
}

AbortCode DriveDevice::on_write(const ObjectEntry& e, std::span<const std::uint8_t> d) {
    if (const AbortCode c = check_pdo_parameter(od_, e, d); c != abort_code::none) return c;
    const std::uint32_t v = get_le(d);
    switch (e.index) {
        case obj::modes_of_operation:
            // Cyclic synchronous torque is the one mode this drive has (0 = no mode).
            if (v != 0 && static_cast<std::int8_t>(v) != cia402::mode_cyclic_synchronous_torque)
                return abort_code::invalid_value;
            od_.set(obj::modes_display, 0, v);
            break;
        case obj::quick_stop_option: {
            const auto code = static_cast<std::int16_t>(v);
            if (code < 0 || code > 8 || code == 3 || code == 4 || code == 7 || code == 8) return abort_code::invalid_value;
            power_.set_quick_stop_option(code);
            break;
        }
        case obj::controlword:
            if (!rpdo_writing_) sdo_controlword_ = true;
            break;
        case 0x1003:
            if (e.sub == 0 && v != 0) return abort_code::invalid_value;  // only 0: clear the history
            for (std::uint8_t s = 1; s <= 4; ++s) od_.set(0x1003, s, 0);
            break;
        case kObjSimulatedFault:
            pending_fault_ = static_cast<std::uint16_t>(v);
            break;
        default: break;
    }
    return abort_code::none;
}

void DriveDevice::power_on(std::int64_t now_ns, Outbox& out) { reset(true, now_ns, out); }

void DriveDevice::reset(bool application, std::int64_t now_ns, Outbox& out) {
    if (application) {
        od_.reset(0x0000, 0xFFFF);
        power_.power_on();
        power_.set_quick_stop_option(2);
    } else {
        od_.reset(0x1000, 0x1FFF);
        // The PDOs are gone: the drive can no longer be commanded, so its torque goes off.
        if (power_.operation_enabled()) power_.apply_controlword(cia402::cw::cmd_disable_voltage);
    }
    last_sync_ns_ = -1;
    last_advance_ns_ = -1;
    acted_power_ = false;
    sync_count_ = 0;
    over_torque_run_ = 0;
    joint_.actuate(false, true, 0.0);
    update_statusword();
    out.push(nmt_.boot(now_ns));
    ++c_.boot_ups;
}

void DriveDevice::on_frame(const Frame& f, std::int64_t now_ns, Outbox& out) {
    ++c_.frames;
    if (f.id == cob::nmt) {
        const NmtState before = nmt_.state();
        const NmtSlave::Reset r = nmt_.on_command(f);
        if (nmt_.state() != before || r != NmtSlave::Reset::none) ++c_.nmt_commands;
        if (r != NmtSlave::Reset::none) {
            reset(r == NmtSlave::Reset::node, now_ns, out);
        } else if (before == NmtState::operational && nmt_.state() != NmtState::operational &&
                   power_.operation_enabled()) {
            // Leaving operational stops the PDOs: take the torque off rather than hold the last one.
            apply_controlword(cia402::cw::cmd_disable_voltage, out);
        }
        return;
    }
    if (f.id == cob::sync) {
        if (nmt_.pdo_allowed()) on_sync(now_ns, out);
        return;
    }
    if (f.id == cob::sdo_rx(cfg_.node)) {
        if (!nmt_.sdo_allowed()) return;
        if (const auto r = sdo_.on_request(f, now_ns)) out.push(*r);
        if (sdo_controlword_) {
            sdo_controlword_ = false;
            apply_controlword(static_cast<std::uint16_t>(od_.get(obj::controlword, 0)), out);
        }
        if (pending_fault_ != 0) {
            const std::uint16_t code = pending_fault_;
            pending_fault_ = 0;
            raise_fault(code, out);
        }
        return;
    }
    if (!nmt_.pdo_allowed()) return;
    rpdo_writing_ = true;
    const RpdoResult r = unpack_rpdo(od_, f);
    rpdo_writing_ = false;
    if (r.pdo == 0) return;
    ++c_.rpdos;
    if (r.length_error) {
        ++c_.rpdo_length_errors;
        emit_emcy(emcy_code::pdo_length, out);  // a warning: the drive keeps running
        return;
    }
    if (r.pdo == 1 && rpdo_event_driven()) {  // event-driven: acts now, not at the next SYNC
        advance_joint(now_ns);
        act(out, false);
    }
}

void DriveDevice::apply_controlword(std::uint16_t cw, Outbox& out) {
    const State before = power_.state();
    power_.apply_controlword(cw);
    if (before == State::fault && power_.state() == State::switch_on_disabled) {
        ++c_.fault_resets;
        od_.set(obj::error_code, 0, 0);
        od_.set(0x1001, 0, 0);
        emit_emcy(emcy_code::error_reset, out);
    }
    update_statusword();
}

void DriveDevice::raise_fault(std::uint16_t code, Outbox& out, bool persists) {
    ++c_.faults;
    power_.raise_fault(persists);
    od_.set(obj::error_code, 0, code);
    od_.set(0x1001, 0, error_register_for(code));
    // Pre-defined error field: newest at sub-index 1, at most 4 kept.
    for (std::uint8_t s = 4; s > 1; --s) od_.set(0x1003, s, od_.get(0x1003, s - 1));
    od_.set(0x1003, 1, code);
    od_.set(0x1003, 0, std::min<std::uint32_t>(4, od_.get(0x1003, 0) + 1));
    joint_.actuate(false, true, 0.0);  // the power stage is off from now on
    acted_power_ = false;
    update_statusword();
    emit_emcy(code, out);
}

void DriveDevice::emit_emcy(std::uint16_t code, Outbox& out) {
    Emcy e;
    e.error_code = code;
    e.error_register = static_cast<std::uint8_t>(od_.get(0x1001, 0));
    if (code != emcy_code::error_reset) e.error_register |= error_register_for(code);
    // Manufacturer bytes: the power state and the NMT state when it happened.
    e.manufacturer[0] = static_cast<std::uint8_t>(power_.state());
    e.manufacturer[1] = static_cast<std::uint8_t>(nmt_.state());
    out.push(emcy_frame(cfg_.node, e));
    ++c_.emcys;
    c_.last_emcy_code = code;
}

void DriveDevice::update_statusword() noexcept {
    std::uint16_t sw = power_.state_bits() | cia402::sw::remote;
    const bool halted = (od_.get(obj::controlword, 0) & cia402::cw::halt) != 0;
    if (internal_limit_) sw |= cia402::sw::internal_limit;
    if (power_.operation_enabled() && !halted) sw |= cia402::sw::drive_follows_command;
    if (power_.operation_enabled() && halted) sw |= cia402::sw::target_reached;  // halted: standstill reached
    od_.set(obj::statusword, 0, sw);
    c_.statusword = sw;
}

void DriveDevice::advance_joint(std::int64_t now_ns) noexcept {
    const double dt = last_advance_ns_ < 0 ? 0.0 : std::clamp((now_ns - last_advance_ns_) * 1e-9, 0.0, 0.1);
    last_advance_ns_ = now_ns;
    joint_.advance(dt);
}

bool DriveDevice::rpdo_event_driven() const noexcept {
    return transmission_type(od_, PdoDirection::rpdo, 1) >= kTransmissionEventDrivenMin;
}

void DriveDevice::act(Outbox& out, bool at_sync) {
    // The last RPDO acts now; at a SYNC then the automatic transitions (fault reaction done,
    // quick stop done), which run at SYNCs only, as a drive's control cycle does.
    apply_controlword(static_cast<std::uint16_t>(od_.get(obj::controlword, 0)), out);
    if (at_sync) power_.tick();

    const auto target = static_cast<std::int16_t>(od_.get_signed(obj::target_torque, 0));
    const int max = od_.get(obj::max_torque, 0);
    const std::int16_t clipped = static_cast<std::int16_t>(std::clamp<int>(target, -max, max));
    internal_limit_ = clipped != target;
    if (internal_limit_) ++c_.torque_clipped;
    over_torque_run_ = internal_limit_ && power_.operation_enabled() ? over_torque_run_ + 1 : 0;
    if (cfg_.over_torque_cycles != 0 && over_torque_run_ >= cfg_.over_torque_cycles) {
        over_torque_run_ = 0;
        raise_fault(emcy_code::excess_torque, out);
    }
    const bool halted = (od_.get(obj::controlword, 0) & cia402::cw::halt) != 0;
    const bool mode_ok = od_.get_signed(obj::modes_display, 0) == cia402::mode_cyclic_synchronous_torque;
    const bool power = power_.operation_enabled();
    const std::int16_t applied = power && !halted && mode_ok ? clipped : 0;
    c_.target_torque = clipped;
    joint_.actuate(power, !power || halted, canopen::torque_nm(cfg_.scaling, applied));
    acted_power_ = power;
    c_.torque_actual = applied;
    c_.applied_torque_nm = joint_.applied_torque();
    od_.set(obj::torque_actual, 0, static_cast<std::uint16_t>(applied));
    update_statusword();
}

void DriveDevice::on_sync(std::int64_t now_ns, Outbox& out) {
    ++c_.syncs;
    ++sync_count_;
    last_sync_ns_ = now_ns;
    advance_joint(now_ns);

    // The SYNC samples the joint as the torque so far left it (the TPDOs carry this sample),
    // and only then does a synchronous RPDO's torque act: a drive's sample never shows the
    // torque of its own SYNC (JointModel's order). An event-driven RPDO acted when it came; the
    // SYNC then only runs the automatic transitions, and acts again only when they changed the
    // power stage (a fault reaction done), so that an arm stepped per torque is not stepped by
    // the SYNC as well (segment_joint.hpp).
    double q = 0.0, qd = 0.0;
    const bool sampled = joint_.sample(q, qd);
    if (sampled) {
        c_.position = position_counts(cfg_.scaling, q);
        od_.set(obj::position_actual, 0, static_cast<std::uint32_t>(c_.position));
        od_.set(obj::velocity_actual, 0, static_cast<std::uint32_t>(velocity_counts(cfg_.scaling, qd)));
    }
    if (!rpdo_event_driven()) {
        act(out, true);
    } else {
        power_.tick();
        if (power_.operation_enabled() != acted_power_) act(out, false);
        update_statusword();
    }
    if (!sampled) {
        // No valid sample (the virtual arm stopped): a drive whose encoder fails faults (its
        // reaction runs until the next SYNC).
        ++c_.sensor_errors;
        const State s = power_.state();
        if (s != State::fault && s != State::fault_reaction_active) raise_fault(emcy_code::incremental_sensor_1, out);
    }

    for (unsigned n = 1; n <= 4; ++n) {
        if (!pdo_valid(od_, PdoDirection::tpdo, n)) continue;
        const unsigned every = std::max<unsigned>(1, transmission_type(od_, PdoDirection::tpdo, n));
        if (sync_count_ % every != 0) continue;
        if (const auto f = pack_tpdo(od_, n)) {
            out.push(*f);
            ++c_.tpdos;
        }
    }
}

void DriveDevice::poll(std::int64_t now_ns, Outbox& out) {
    if (const auto h = nmt_.poll(now_ns, static_cast<std::uint16_t>(od_.get(0x1017, 0)))) {
        out.push(*h);
        ++c_.heartbeats;
    }
    if (const auto a = sdo_.poll(now_ns)) out.push(*a);
    if (cfg_.sync_timeout_ns > 0 && power_.operation_enabled() && last_sync_ns_ >= 0 &&
        now_ns - last_sync_ns_ > cfg_.sync_timeout_ns) {
        ++c_.sync_timeouts;
        raise_fault(emcy_code::communication, out);
    }
}

std::int64_t DriveDevice::next_poll_ns(std::int64_t now_ns) const noexcept {
    std::int64_t t = std::min(nmt_.next_heartbeat_ns(static_cast<std::uint16_t>(od_.get(0x1017, 0))), sdo_.deadline_ns());
    if (cfg_.sync_timeout_ns > 0 && power_.operation_enabled() && last_sync_ns_ >= 0)
        t = std::min(t, last_sync_ns_ + cfg_.sync_timeout_ns + 1);
    return std::max(t, now_ns);
}

}  // namespace vdc::drive_sim
