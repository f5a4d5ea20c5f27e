#include "vdcbus/canopen/cia402.hpp"

namespace vdc::canopen::cia402 {

const char* to_string(State s) noexcept {
    switch (s) {
        case State::not_ready_to_switch_on: return "not ready to switch on";
        case State::switch_on_disabled: return "switch on disabled";
        case State::ready_to_switch_on: return "ready to switch on";
        case State::switched_on: return "switched on";
        case State::operation_enabled: return "operation enabled";
        case State::quick_stop_active: return "quick stop active";
        case State::fault_reaction_active: return "fault reaction active";
        case State::fault: return "fault";
        case State::unknown: return "unknown";
    }
    return "?";
}

}  // namespace vdc::canopen::cia402
