// The CAN edge of vdc-dump: CAN frames from a capture (pcap link types DLT_CAN_SOCKETCAN,
// DLT_LINUX_SLL and DLT_LINUX_SLL2 with the CAN protocols, or a candump log) are reassembled
// per identifier with the protocol library's proto::CanReassembler into whole vdc messages,
// which go to the same decode_vdc_message as an Ethernet payload. What only CAN has — the
// identifier as the sender's identity, segment errors — is recorded in DecodedFrame::can.
// Pure: no I/O, no clock.
#pragma once
#include <array>
#include <cstddef>
#include <cstdint>
#include <map>
#include <span>
#include <string>
#include <vector>

#include "frame.hpp"
#include "vdcbus/protocol/can.hpp"

namespace vdc::dump {

// SocketCAN's can_id flag bits and CAN FD flags (linux/can.h; kept here so this stays pure).
constexpr std::uint32_t kCanEffFlag = 0x80000000u;
constexpr std::uint32_t kCanRtrFlag = 0x40000000u;
constexpr std::uint32_t kCanErrFlag = 0x20000000u;
constexpr std::uint32_t kCanEffMask = 0x1FFFFFFFu;
constexpr std::uint8_t kCanFdBrs = 0x01;
constexpr std::uint8_t kCanFdEsi = 0x02;
constexpr std::uint8_t kCanFdFdf = 0x04;

// One CAN frame as captured.
struct CanRecord {
    std::int64_t timestamp_ns = 0;
    std::uint32_t can_id = 0;   // with kCanEff/Rtr/ErrFlag
    bool fd = false;
    bool xl = false;            // CAN XL: never vdcbus traffic
    std::uint8_t fd_flags = 0;  // kCanFdBrs | kCanFdEsi
    std::uint8_t len = 0;       // data bytes (≤ 64)
    std::array<std::uint8_t, proto::kCanFdData> data{};
};

// The link types a CAN capture comes in. SocketCAN's own header (can_id, len, flags, 2
// reserved, then data) is the same in all three; only the byte order of can_id differs:
// network order in DLT_CAN_SOCKETCAN (libpcap converts it when capturing), host order after
// the cooked (SLL) headers of the "any" device (libpcap swaps it when the file came from a
// host of the other byte order).
enum class CanLinkType : std::uint8_t { socketcan, sll, sll2 };
constexpr int kDltCanSocketcan = 227;
constexpr int kDltLinuxSll = 113;
constexpr int kDltLinuxSll2 = 276;

// One pcap record of a CAN link type. True with `out` filled when it holds a CAN or CAN FD
// frame; false (with `why`) for anything else: another protocol on the "any" device, a
// record too short for the header.
bool parse_can_record(CanLinkType link, std::span<const std::uint8_t> bytes, std::int64_t timestamp_ns, CanRecord& out,
                      std::string& why);

// The inverse for `vdc-dump --candump LOG -w OUT`: the DLT_CAN_SOCKETCAN record of a frame
// (16 bytes classic, 72 FD, as SocketCAN delivers them).
std::vector<std::uint8_t> socketcan_record(const CanRecord& r);

// True for an 11-bit data frame whose function is one of the protocol's (0-8, §6.2).
bool is_vdc_identifier(const CanRecord& r);

// Reassembly per identifier, in capture order, into DecodedFrames (events).
class CanMessageStream {
public:
    explicit CanMessageStream(const proto::WireScales& scales) : scales_(scales) {}
    // One captured frame: appends what it completed or revealed (0, 1 or 2 events: a lost last
    // segment found by a new index 0, then possibly that new single-segment message).
    void push(const CanRecord& r, std::vector<DecodedFrame>& out);
    // End of the capture: one unfinished_at_end event per identifier inside a message.
    void finish(std::int64_t timestamp_ns, std::vector<DecodedFrame>& out);

private:
    // What the reassembler does not report: since when an identifier's message is in
    // progress and in how many segments (for the events), and whether the frames of an
    // already dropped message are still coming (so that one lost segment is one lost message).
    struct IdState {
        bool in_progress = false;
        bool skipping = false;
        std::int64_t first_ns = 0;
        std::size_t segments = 0;
    };
    DecodedFrame event(const CanRecord& r, CanEvent e) const;
    // The unfinished message of `st` reported lost (its last segment never came), and `st` reset.
    DecodedFrame lost_message(const CanRecord& r, IdState& st) const;

    proto::WireScales scales_;
    proto::CanReassembler reasm_;
    std::map<std::uint32_t, IdState> ids_;
};

}  // namespace vdc::dump
