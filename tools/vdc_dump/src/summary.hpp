// Cycle reconstruction over a capture (A request → A replies → B → C replies → D, keyed by
// the cycle counter) and the statistics `vdc-dump --summary` reports. Pure: frames in,
// numbers out (timestamps are the capture's).
#pragma once
#include <cstddef>
#include <cstdint>
#include <map>
#include <unordered_map>
#include <vector>

#include "frame.hpp"
#include "tag_check.hpp"

namespace vdc::dump {

struct Percentiles {
    std::size_t n = 0;
    double p50 = 0, p99 = 0, max = 0, min = 0, mean = 0;
};
// Nearest-rank percentiles of `v` (microseconds), support::percentile's convention.
Percentiles percentiles(std::vector<double> v);

struct ModuleStats {
    std::uint64_t a_replies = 0;      // intact A replies in their cycle
    std::uint64_t c_replies = 0;
    std::uint64_t lost_a = 0;         // asked by an A request, no intact, in-time A reply
    std::uint64_t lost_c = 0;         // sent a B package, no intact, in-time C reply
    std::uint64_t duplicate = 0;      // a second intact copy of the same (cycle, type, address)
    std::uint64_t out_of_order = 0;   // stale (its cycle is not the newest) or before its trigger
    std::uint64_t late = 0;           // after the master closed the phase (next phase or cycle seen): unused, lost
    std::uint64_t near_deadline = 0;  // used here, but its phase ended near the master's deadline
    std::uint64_t crc_errors = 0;     // frames from this module that failed the CRC (address as read)
    std::uint64_t decode_errors = 0;  // CRC fine, payload rejected (bad_length, bad_address, ...)
    std::uint64_t saturated = 0;      // packages with the SATURATED bit (to or from the module)
    // CAN only, attributed by the identifier (the sender's identity), not by what a message says:
    std::uint64_t identity_mismatch = 0;  // a message on this module's identifier that is not its own: dropped
    std::uint64_t segment_errors = 0;     // frames on its identifiers the reassembler refused
    std::uint64_t messages_lost = 0;      // its messages dropped by the reassembler (a segment lost)
    std::vector<double> a_latency_us;  // A reply − A request
    std::vector<double> c_latency_us;  // C reply − the B frame carrying its package
};

struct MasterStats {
    std::uint64_t a_requests = 0, b_frames = 0, d_frames = 0;
    std::uint64_t duplicate = 0, out_of_order = 0, crc_errors = 0, decode_errors = 0;
    std::uint64_t missing_b = 0;  // asked module with no B package in its cycle
    std::uint64_t missing_d = 0;  // asked module with no D package in its cycle
    std::uint64_t identity_mismatch = 0, segment_errors = 0, messages_lost = 0;  // CAN, as ModuleStats
};

// CAN captures: reassembly and identity (docs/protocol.md §6).
struct CanStats {
    std::uint64_t messages = 0;               // complete messages on vdc identifiers
    std::uint64_t segments = 0;               // frames those messages took
    std::uint64_t multi_segment_messages = 0;
    std::uint64_t not_vdc_frames = 0;         // extended, remote, error frames, functions > 8
    std::uint64_t segment_errors = 0;         // every refused frame and every lost last segment
    std::uint64_t out_of_order = 0, without_start = 0, lost_last_segment = 0, too_long = 0, no_slot = 0,
                  empty_frames = 0;
    std::uint64_t messages_lost = 0;          // messages the reassembler dropped (one per lost message)
    std::uint64_t unfinished_at_end = 0;      // identifiers inside a message when the capture ended
    std::uint64_t identity_mismatch = 0;      // complete, intact, but not a message of their identifier
};

struct CycleReport {
    std::uint32_t cycle = 0;
    bool has_a_request = false;
    bool complete = false;
    bool cut_by_capture_end = false;  // the newest cycle, capture ended before its D
    bool stopped_by_master = false;   // the master sent STATE_COMMAND in this cycle before its D
    double comm_us = -1;              // A request → last D frame; -1 if either is missing
    std::map<std::uint8_t, double> a_latency_us, c_latency_us;
    std::vector<std::uint8_t> lost_a, lost_c;  // addresses
};

struct Summary {
    bool can = false;                  // the capture was CAN (CanStats and identifiers apply)
    CanStats can_stats;
    std::uint64_t frames = 0;          // records in the capture
    std::uint64_t other_frames = 0;    // not Ethernet or another EtherType
    std::uint64_t vdc_messages = 0;
    std::uint64_t management_messages = 0;
    std::uint64_t undecodable = 0;     // header unreadable / unknown type (no attribution)
    double a_deadline_us = 0, c_deadline_us = 0, margin_us = 0;  // as given (0: unknown)
    std::uint64_t cycles = 0;
    std::uint64_t complete_cycles = 0;
    std::uint64_t incomplete_cycles = 0;
    std::vector<double> comm_us;
    std::vector<CycleReport> per_cycle;  // in order of first appearance
    std::map<std::uint8_t, ModuleStats> modules;
    MasterStats master;
    bool auth_key = false;  // --auth-key given: the tag counts are verdicts
    TagCounts auth;         // vdc messages per tag verdict (TagChecker)
};

class CycleTracker {
public:
    // The master's reply deadlines after its wake-up (vdc-master --a-deadline/--c-deadline ×
    // period), when known (> 0): replies captured before a next-phase frame that itself came
    // after A request + deadline − margin are near_deadline (the master may have missed them).
    struct Deadlines {
        double a_us = 0, c_us = 0, margin_us = 50;
    };
    CycleTracker() = default;
    explicit CycleTracker(const Deadlines& d) : dl_(d) {}
    void record() { ++s_.frames; }  // one record of the capture (a frame: Ethernet or CAN)
    // One event of the link edge: an Ethernet frame, or a CAN message, segment error or other frame.
    void add(const DecodedFrame& f);
    Summary finish();

private:
    struct ModuleSlot {
        bool asked = false;
        std::int64_t a_reply_ns = -1, b_ns = -1, c_reply_ns = -1, d_ns = -1;
    };
    struct Cycle {
        std::uint32_t cycle = 0;
        std::int64_t a_request_ns = -1, first_b_ns = -1, last_b_ns = -1, first_d_ns = -1, last_d_ns = -1;
        std::uint8_t first = 0, count = 0;
        std::map<std::uint8_t, ModuleSlot> slots;
        std::map<std::uint32_t, int> seen;  // (type << 8 | address-or-first) → copies
    };
    Cycle& cycle(std::uint32_t c);
    bool add_can(const DecodedFrame& f);  // false: the event ends here (not a usable message)
    bool stale(std::uint32_t c) const { return have_newest_ && proto::cycle_newer(newest_, c); }
    void note_newest(std::uint32_t c);

    Deadlines dl_;
    Summary s_;
    std::unordered_map<std::uint32_t, std::size_t> index_;
    std::vector<Cycle> cycles_;
    std::uint32_t newest_ = 0;
    bool have_newest_ = false;
    bool stopped_in_newest_ = false;  // a master STATE_COMMAND after the newest cycle's A request
};

}  // namespace vdc::dump
