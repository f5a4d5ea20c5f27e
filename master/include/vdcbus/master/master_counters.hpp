// Counted on the master's side, so that a frame the master lost or refused is never blamed on
// a module: the JSON summary's "master_side" and the run's final line (docs/master.md).
#pragma once
#include <cstdint>

namespace vdc::master {

struct MasterCounters {
    std::uint64_t frames = 0;             // messages handed to MasterNode::handle
    std::uint64_t rejected_frames = 0;    // failed to decode, or from a sender that is not ours
    std::uint64_t late_replies = 0;       // of an earlier cycle or phase (discarded)
    std::uint64_t duplicate_replies = 0;  // a second reply of a module in one exchange
    std::uint64_t encode_errors = 0;      // a message that could not be encoded (not sent)
    std::uint64_t send_errors = 0;        // sends the transport refused (the edge reports them)
    std::uint64_t kernel_drops = 0;       // frames the kernel dropped on the master's socket (the edge reads them)
    // With a key (MasterOptions::auth): frames refused before anything of them was used.
    std::uint64_t auth_no_tag = 0;
    std::uint64_t auth_wrong_key = 0;  // another key id, or a tag of the wrong length
    std::uint64_t auth_bad_tag = 0;    // forged, altered, another sender's, or an earlier session's
    std::uint64_t auth_no_session = 0;       // a session-keyed frame from a station with no key of this session
    std::uint64_t management_not_newer = 0;  // a module's report whose sequence is not after its last (replay, repeat)
};

}  // namespace vdc::master
