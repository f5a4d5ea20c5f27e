#include "vdcbus/canopen/cia402_sequencer.hpp"

namespace vdc::canopen::cia402 {

const char* to_string(Target t) noexcept {
    switch (t) {
        case Target::disabled: return "disabled";
        case Target::operation_enabled: return "operation enabled";
        case Target::quick_stop: return "quick stop";
    }
    return "?";
}

void PowerSequencer::request(Target t, std::int64_t now_ns) noexcept {
    if (t == target_ && progress_ != Progress::timed_out) return;
    target_ = t;
    target_since_ns_ = now_ns;
    progress_ = Progress::in_progress;
}

void PowerSequencer::request_fault_reset(std::int64_t now_ns) noexcept {
    reset_ = Reset::low;
    reset_retries_ = 0;
    reset_since_ns_ = now_ns;
    reset_failed_ = false;
}

std::uint16_t PowerSequencer::towards_target(State s) const noexcept {
    switch (target_) {
        case Target::disabled: return cw::cmd_disable_voltage;
        case Target::quick_stop:
            return s == State::operation_enabled || s == State::quick_stop_active ? cw::cmd_quick_stop
                                                                                  : cw::cmd_disable_voltage;
        case Target::operation_enabled:
            switch (s) {
                case State::switch_on_disabled: return cw::cmd_shutdown;
                case State::ready_to_switch_on: return cw::cmd_switch_on;
                case State::switched_on:
                case State::operation_enabled: return cw::cmd_enable_operation;
                // Leave quick stop through switch on disabled, then start over.
                default: return cw::cmd_disable_voltage;
            }
    }
    return cw::cmd_disable_voltage;
}

std::uint16_t PowerSequencer::exec(std::uint16_t statusword, bool halt, std::int64_t now_ns) noexcept {
    state_ = decode_state(statusword);
    std::uint16_t out = cw::cmd_disable_voltage;
    if (state_ == State::fault || state_ == State::fault_reaction_active) {
        switch (reset_) {
            case Reset::none: out = cw::cmd_disable_voltage; break;
            case Reset::low:  // bit 7 low for one cycle, so the next one is a rising edge
                out = cw::cmd_disable_voltage;
                if ((last_cw_ & cw::fault_reset) == 0) {
                    out = cw::cmd_fault_reset;
                    reset_ = Reset::high;
                    reset_since_ns_ = now_ns;
                }
                break;
            case Reset::high:
                out = cw::cmd_fault_reset;
                if (now_ns - reset_since_ns_ >= o_.fault_reset_hold_ns) {
                    if (++reset_retries_ > o_.fault_reset_retries) {
                        reset_ = Reset::none;
                        reset_failed_ = true;
                    } else {
                        reset_ = Reset::low;
                    }
                    out = cw::cmd_disable_voltage;
                }
                break;
        }
    } else {
        if (reset_ != Reset::none) reset_ = Reset::none;  // the fault is gone
        out = towards_target(state_);
        if (halt && (out & cw::enable_operation)) out |= cw::halt;
    }
    if (progress_ == Progress::in_progress || progress_ == Progress::reached) {
        const bool reached = (target_ == Target::operation_enabled && state_ == State::operation_enabled) ||
                             (target_ == Target::quick_stop &&
                              (state_ == State::quick_stop_active || state_ == State::switch_on_disabled)) ||
                             (target_ == Target::disabled && (state_ == State::switch_on_disabled ||
                                                              state_ == State::not_ready_to_switch_on));
        if (reached) progress_ = Progress::reached;
        else if (progress_ == Progress::reached) {
            progress_ = Progress::in_progress;  // fell out of the target (a fault, a local stop)
            target_since_ns_ = now_ns;
        } else if (target_ == Target::operation_enabled && now_ns - target_since_ns_ > o_.enable_timeout_ns)
            progress_ = Progress::timed_out;
    }
    last_cw_ = out;
    return out;
}

}  // namespace vdc::canopen::cia402
