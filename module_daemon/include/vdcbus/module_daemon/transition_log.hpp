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
    auth,        // frames refused for their tag, or tagged frames this keyless node cannot check: `auth`, `count`
};

// Why frames were refused for authentication (logged at the 1st, 10th, 100th ... of each, so a
// mismatched key says so at once without flooding the log).
enum class AuthNotice : std::uint8_t {
    no_tag,              // untagged frames while this node has the bus key (a master without it?)
    wrong_key,           // tagged with another key id or tag length
    bad_tag,             // tags that do not check (another bus key, a forger, an earlier session)
    tagged_without_key,  // keyed tags arrive but this node has no key (vdc-moduled without --auth-key)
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
    AuthNotice auth = AuthNotice::no_tag;  // kind == auth
    std::uint64_t count = 0;               // kind == auth: refusals of that kind so far
};

}  // namespace vdc::moduled
