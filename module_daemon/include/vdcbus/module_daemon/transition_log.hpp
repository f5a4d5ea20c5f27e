// One state-machine record, pushed by the real-time thread into an rt::SpscRing and printed
// by a non-RT thread (spdlog). Trivially copyable, fixed size.
#pragma once
#include <cstdint>

#include "vdcbus/module_daemon/state_machine.hpp"
#include "vdcbus/protocol/management.hpp"

namespace vdc::moduled {

struct TransitionRecord {
    std::int64_t t_ns = 0;      // time handed to ModuleNode
    std::uint32_t cycle = 0;    // the current A cycle
    std::uint32_t fault_bits = 0;
    State from = State::boot;
    State to = State::boot;
    Event event = Event::discovery;
    proto::ReportResult result = proto::ReportResult::accepted;  // refused commands are logged too
};

}  // namespace vdc::moduled
