// Which frames of a candump log vdc-replay puts on a CAN bus. A vdc message on CAN is cut into
// segments (docs/protocol.md §6.4), and only the whole message tells its type, so the choice is
// made per message: each identifier's frames are reassembled (proto::CanReassembler) in log
// order, and every segment of a selected message is sent, in the recorded order and timing.
// The default selection, the master's types, is exactly the master's functions 0, 2, 3, 4 and
// 7 (§6.2: a type has one function), so the modules' own frames are never replayed. Pure.
#pragma once
#include <cstdint>
#include <set>
#include <span>
#include <vector>

#include "can_link.hpp"
#include "selection.hpp"

namespace vdc::replay {

struct CanFrameChoice {
    Verdict verdict = Verdict::not_vdc;
    proto::MsgType type{};  // the message's type (when it reassembled and decoded)
};

// One choice per frame of `log`, in its order. Verdicts: send; not_vdc (an extended, remote or
// error frame, CAN XL, or a function the protocol does not have); incomplete (a segment of a
// message that never completed: a lost or out-of-order segment, an empty frame, the log's end);
// corrupt (reassembled, but not a vdc message that decodes, or not one of the identifier it came
// on: the receiver drops both); type (its type is not in `types`; empty: every type).
std::vector<CanFrameChoice> choose_can_frames(std::span<const dump::CanRecord> log,
                                              const std::set<proto::MsgType>& types);

}  // namespace vdc::replay
