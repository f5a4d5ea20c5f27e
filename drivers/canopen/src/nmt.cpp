#include "vdcbus/canopen/nmt.hpp"

#include <cstdint>

#include "vdcbus/canopen/cob_id.hpp"

namespace vdc::canopen {

const char* to_string(NmtCommand c) noexcept {
    switch (c) {
        case NmtCommand::start: return "start";
        case NmtCommand::stop: return "stop";
        case NmtCommand::enter_pre_operational: return "enter pre-operational";
        case NmtCommand::reset_node: return "reset node";
        case NmtCommand::reset_communication: return "reset communication";
    }
    return "?";
}

const char* to_string(NmtState s) noexcept {
    switch (s) {
        case NmtState::boot_up: return "boot-up";
        case NmtState::stopped: return "stopped";
        case NmtState::operational: return "operational";
        case NmtState::pre_operational: return "pre-operational";
    }
    return "?";
}

Frame nmt_frame(NmtCommand command, std::uint8_t node) {
    return make_frame(cob::nmt, {static_cast<std::uint8_t>(command), node});
}

std::optional<NmtRequest> parse_nmt(const Frame& f) noexcept {
    if (f.id != cob::nmt || f.len != 2) return std::nullopt;
    switch (f.data[0]) {
        case 0x01:
        case 0x02:
        case 0x80:
        case 0x81:
        case 0x82: return NmtRequest{static_cast<NmtCommand>(f.data[0]), f.data[1]};
        default: return std::nullopt;
    }
}

Frame heartbeat_frame(std::uint8_t node, NmtState state) {
    return make_frame(cob::heartbeat(node), {static_cast<std::uint8_t>(state)});
}

std::optional<NmtState> parse_heartbeat(const Frame& f) noexcept {
    if ((f.id & 0x780) != cob::heartbeat_base || (f.id & 0x7F) == 0 || f.id > 0x7FF || f.len != 1)
        return std::nullopt;
    switch (f.data[0] & 0x7F) {
        case 0x00: return NmtState::boot_up;
        case 0x04: return NmtState::stopped;
        case 0x05: return NmtState::operational;
        case 0x7F: return NmtState::pre_operational;
        default: return std::nullopt;
    }
}

Frame NmtSlave::boot(std::int64_t now_ns) {
    state_ = NmtState::pre_operational;
    last_heartbeat_ns_ = now_ns;  // the boot-up message counts as the first heartbeat
    return heartbeat_frame(node_, NmtState::boot_up);
}

NmtSlave::Reset NmtSlave::on_command(const Frame& f) {
    const auto r = parse_nmt(f);
    if (!r || (r->node != 0 && r->node != node_)) return Reset::none;
    switch (r->command) {
        case NmtCommand::start: state_ = NmtState::operational; return Reset::none;
        case NmtCommand::stop: state_ = NmtState::stopped; return Reset::none;
        case NmtCommand::enter_pre_operational: state_ = NmtState::pre_operational; return Reset::none;
        case NmtCommand::reset_node: state_ = NmtState::boot_up; return Reset::node;
        case NmtCommand::reset_communication: state_ = NmtState::boot_up; return Reset::communication;
    }
    return Reset::none;
}

std::optional<Frame> NmtSlave::poll(std::int64_t now_ns, std::uint16_t producer_ms) {
    if (producer_ms == 0 || state_ == NmtState::boot_up) return std::nullopt;
    const std::int64_t period = static_cast<std::int64_t>(producer_ms) * 1'000'000;
    if (now_ns - last_heartbeat_ns_ < period) return std::nullopt;
    // Keep the schedule (no drift from late polls), but never send a burst to catch up.
    last_heartbeat_ns_ += period;
    if (now_ns - last_heartbeat_ns_ >= period) last_heartbeat_ns_ = now_ns;
    return heartbeat_frame(node_, state_);
}

std::int64_t NmtSlave::next_heartbeat_ns(std::uint16_t producer_ms) const noexcept {
    if (producer_ms == 0 || state_ == NmtState::boot_up) return INT64_MAX;
    return last_heartbeat_ns_ + static_cast<std::int64_t>(producer_ms) * 1'000'000;
}

}  // namespace vdc::canopen
