// One state-machine record, pushed by the real-time thread into an rt::SpscRing and printed
// by a non-RT thread (spdlog). Trivially copyable, fixed size.
#pragma once
#include <array>
#include <cstdint>

#include "vdcbus/module_daemon/state_machine.hpp"
#include "vdcbus/protocol/management.hpp"

namespace vdc::moduled {

enum class RecordKind : std::uint8_t {
    transition,  // a state change or a refused command of the node
    replaced,    // the host swapped a spare in for the node: `from` is the old node's state, `serial` the spare's
};

struct TransitionRecord {
    std::int64_t t_ns = 0;      // time handed to ModuleNode
    std::uint32_t cycle = 0;    // the current A cycle
    std::uint32_t fault_bits = 0;
    State from = State::boot;
    State to = State::boot;
    Event event = Event::discovery;
    proto::ReportResult result = proto::ReportResult::accepted;  // refused commands are logged too
    RecordKind kind = RecordKind::transition;
    std::array<char, 16> serial{};  // kind == replaced: the spare's serial (not NUL-terminated when 16 long)
};

}  // namespace vdc::moduled
