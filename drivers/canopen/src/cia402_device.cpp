#include "vdcbus/canopen/cia402_device.hpp"

namespace vdc::canopen::cia402 {

const char* to_string(Command c) noexcept {
    switch (c) {
        case Command::none: return "none";
        case Command::shutdown: return "shutdown";
        case Command::switch_on: return "switch on";
        case Command::enable_operation: return "enable operation";
        case Command::disable_voltage: return "disable voltage";
        case Command::quick_stop: return "quick stop";
        case Command::fault_reset: return "fault reset";
    }
    return "?";
}

Command decode_command(std::uint16_t c, std::uint16_t previous) noexcept {
    if (c & cw::fault_reset) return (previous & cw::fault_reset) ? Command::none : Command::fault_reset;
    if (!(c & cw::enable_voltage)) return Command::disable_voltage;
    if (!(c & cw::quick_stop)) return Command::quick_stop;
    if (!(c & cw::switch_on)) return Command::shutdown;
    if (!(c & cw::enable_operation)) return Command::switch_on;  // also "disable operation"
    return Command::enable_operation;
}

void DevicePowerMachine::go(State s) noexcept {
    if (s == state_) return;
    state_ = s;
    ++transitions_;
    quick_stop_ticked_ = false;
}

void DevicePowerMachine::power_on() noexcept {
    state_ = State::not_ready_to_switch_on;
    last_cw_ = 0;
    go(State::switch_on_disabled);
}

void DevicePowerMachine::raise_fault(bool cause_persists) noexcept {
    cause_persists_ = cause_persists;
    ++faults_;
    if (state_ != State::fault) go(State::fault_reaction_active);
}

void DevicePowerMachine::apply_controlword(std::uint16_t controlword) noexcept {
    const Command c = decode_command(controlword, last_cw_);
    last_cw_ = controlword;
    switch (state_) {
        case State::switch_on_disabled:
            if (c == Command::shutdown) go(State::ready_to_switch_on);  // 2
            break;
        case State::ready_to_switch_on:
            if (c == Command::switch_on) go(State::switched_on);  // 3
            else if (c == Command::enable_operation) {
                go(State::switched_on);  // 3, then 4 at once ("switch on + enable operation")
                go(State::operation_enabled);
            } else if (c == Command::disable_voltage || c == Command::quick_stop)
                go(State::switch_on_disabled);  // 7
            break;
        case State::switched_on:
            if (c == Command::enable_operation) go(State::operation_enabled);  // 4
            else if (c == Command::shutdown) go(State::ready_to_switch_on);   // 6
            else if (c == Command::disable_voltage || c == Command::quick_stop)
                go(State::switch_on_disabled);  // 10
            break;
        case State::operation_enabled:
            if (c == Command::switch_on) go(State::switched_on);              // 5
            else if (c == Command::shutdown) go(State::ready_to_switch_on);   // 8
            else if (c == Command::disable_voltage) go(State::switch_on_disabled);  // 9
            else if (c == Command::quick_stop) {
                go(State::quick_stop_active);  // 11
                if (quick_stop_option_ == 0) go(State::switch_on_disabled);  // 0: disable drive at once
            }
            break;
        case State::quick_stop_active:
            if (c == Command::disable_voltage) go(State::switch_on_disabled);  // 12
            else if (c == Command::enable_operation && quick_stop_option_ >= 5) go(State::operation_enabled);  // 16
            break;
        case State::fault:
            if (c == Command::fault_reset && !cause_persists_) go(State::switch_on_disabled);  // 15
            break;
        case State::not_ready_to_switch_on:
        case State::fault_reaction_active:
        case State::unknown: break;
    }
}

void DevicePowerMachine::tick() noexcept {
    switch (state_) {
        case State::not_ready_to_switch_on: go(State::switch_on_disabled); break;  // 1
        case State::fault_reaction_active: go(State::fault); break;                 // 14
        case State::quick_stop_active:
            // The simulated stop takes one cycle (torque is zero from the moment it starts).
            if (quick_stop_option_ <= 4) {
                if (quick_stop_ticked_) go(State::switch_on_disabled);  // 12
                else quick_stop_ticked_ = true;
            }
            break;
        default: break;
    }
}

}  // namespace vdc::canopen::cia402
