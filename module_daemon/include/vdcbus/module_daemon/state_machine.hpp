// The module's life cycle (docs/module-daemon.md, "States"): boot → discovered → configured →
// enabled, plus fault (torque off, brake on). Stop and disable go back to configured; reset
// clears a fault (back to configured). Pure: a table of allowed transitions, nothing else.
#pragma once
#include <cstdint>

#include "vdcbus/protocol/management.hpp"

namespace vdc::moduled {

enum class State : std::uint8_t { boot, discovered, configured, enabled, fault };

// What asks for a transition: a valid master command, or the module's own safety checks.
enum class Event : std::uint8_t { discovery, configure, enable, disable, stop, reset, fault_raised };

struct Transition {
    bool accepted = false;  // false: not allowed in the current state (state unchanged)
    State from = State::boot;
    State to = State::boot;
    bool changed() const { return accepted && from != to; }
};

// The state as the wire carries it (docs/protocol.md §3.5): boot and discovered are both
// "unconfigured" to the master.
constexpr proto::ModuleState wire_state(State s) {
    switch (s) {
        case State::boot:
        case State::discovered: return proto::ModuleState::unconfigured;
        case State::configured: return proto::ModuleState::configured;
        case State::enabled: return proto::ModuleState::enabled;
        case State::fault: return proto::ModuleState::fault;
    }
    return proto::ModuleState::fault;
}

constexpr const char* to_string(State s) {
    switch (s) {
        case State::boot: return "boot";
        case State::discovered: return "discovered";
        case State::configured: return "configured";
        case State::enabled: return "enabled";
        case State::fault: return "fault";
    }
    return "?";
}

constexpr const char* to_string(Event e) {
    switch (e) {
        case Event::discovery: return "discovery";
        case Event::configure: return "configure";
        case Event::enable: return "enable";
        case Event::disable: return "disable";
        case Event::stop: return "stop";
        case Event::reset: return "reset";
        case Event::fault_raised: return "fault";
    }
    return "?";
}

class StateMachine {
public:
    State state() const { return state_; }

    // Apply one event; returns what happened. Allowed (anything else is refused):
    //   discovery     boot → discovered; elsewhere no change
    //   configure     boot | discovered | configured → configured   (not while enabled/fault)
    //   enable        configured → enabled; enabled → enabled
    //   disable, stop enabled → configured; elsewhere no change (always accepted: safe direction)
    //   reset         fault → configured; configured → configured
    //   fault_raised  any → fault
    Transition apply(Event e) {
        const State from = state_;
        State to = from;
        bool ok = true;
        switch (e) {
            case Event::discovery:
                if (from == State::boot) to = State::discovered;
                break;
            case Event::configure:
                ok = from == State::boot || from == State::discovered || from == State::configured;
                if (ok) to = State::configured;
                break;
            case Event::enable:
                ok = from == State::configured || from == State::enabled;
                if (ok) to = State::enabled;
                break;
            case Event::disable:
            case Event::stop:
                if (from == State::enabled) to = State::configured;
                break;
            case Event::reset:
                ok = from == State::fault || from == State::configured;
                if (ok) to = State::configured;
                break;
            case Event::fault_raised: to = State::fault; break;
        }
        if (ok) state_ = to;
        return {ok, from, ok ? to : from};
    }

private:
    State state_ = State::boot;
};

}  // namespace vdc::moduled
