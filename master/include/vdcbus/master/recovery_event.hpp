// One thing that happened to the arm's modules while it ran: the records of the JSON summary's
// "events" (docs/master.md, "Recovery"). Made on the management path (a hold, a descriptor read,
// a resume), never in a steady cycle.
#pragma once
#include <cstdint>
#include <string>

namespace vdc::master {

enum class RecoveryKind : std::uint8_t {
    hold,                  // a module was lost or faulted: every module stopped, the bus kept alive
    replacement_refused,   // a module offered for the vacant position does not fit it
    replacement_accepted,  // it does, and was configured into the session
    resumed,               // every position filled and enabled again: the arm runs
};
const char* to_string(RecoveryKind k);

struct RecoveryEvent {
    RecoveryKind kind = RecoveryKind::hold;
    std::int64_t t_ns = 0;    // the node's time (vdc-master: CLOCK_MONOTONIC, rt::now_ns)
    std::uint64_t cycle = 0;  // cycles run so far (the CSV's cycle column)
    int module = -1;          // 0-based chain position, -1 for the whole arm
    std::string module_name;
    std::string reason;
    std::string serial_before, serial_after;  // replacement_accepted
    std::string field, expected, got;         // replacement_refused: the first field that differs
};

}  // namespace vdc::master
