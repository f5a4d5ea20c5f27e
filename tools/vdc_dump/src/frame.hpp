// One vdc message decoded with the protocol library's decoders (no second decoder here): the
// vdc message header, then the payload by type for the profile in the header. The link layer
// is a thin edge in front of it: decode_frame takes an Ethernet frame (14-byte header, then the
// message); can_link.hpp reassembles CAN segments into the same message bytes and records the
// identifier it came on. Both produce a DecodedFrame; printing and --summary use only that.
// Pure: no I/O, no clock.
#pragma once
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "vdcbus/core/communication.hpp"
#include "vdcbus/protocol/auth.hpp"
#include "vdcbus/protocol/config.hpp"
#include "vdcbus/protocol/cyclic.hpp"
#include "vdcbus/protocol/ethernet.hpp"
#include "vdcbus/protocol/management.hpp"
#include "vdcbus/protocol/message.hpp"

namespace vdc::dump {

// One module's package of a cyclic message (A/C: the reply's one package; B/D: each).
struct Package {
    std::uint8_t address = 0;
    std::uint8_t status = 0;  // kPkgSaturated | kPkgFault | kPkgEnabled
    CommA a;
    CommB b;
    CommC c;
    CommD d;
};

enum class Link : std::uint8_t { ethernet, can };

// What a CAN record (or the reassembly of several) says beyond the vdc message.
enum class CanEvent : std::uint8_t {
    message,        // a complete message on a vdc identifier (decoded like an Ethernet payload)
    not_vdc,        // extended, remote or error frame, or function > 8: not vdcbus traffic
    segment_error,  // the reassembler dropped (part of) a message on this identifier
};

// Why segments of one identifier were dropped (docs/protocol.md §6.4).
enum class SegmentError : std::uint8_t {
    none,
    out_of_order,       // an index other than the expected one: the partial message is lost
    without_start,      // a continuation with no index 0 before it on this identifier
    lost_last_segment,  // a new index 0 while a message was unfinished: its last segment(s) never came
    too_long,           // more than a reassembly slot holds, or more than 128 segments
    no_slot,            // every reassembly slot was busy
    empty_frame,        // no data byte, so no segment header
    unfinished_at_end,  // the capture ended inside a message (not counted lost: the capture cut it)
};
const char* segment_error_name(SegmentError e);

struct CanInfo {
    CanEvent event = CanEvent::message;
    std::uint32_t raw_id = 0;  // SocketCAN can_id, with the EFF/RTR/ERR flag bits (linux/can.h)
    std::uint32_t id = 0;      // the 11-bit identifier (vdc frames) or the 29-bit one
    bool fd = false;           // CAN FD frame (of the last segment)
    std::uint8_t fd_flags = 0; // SocketCAN's: BRS 0x01, ESI 0x02
    std::size_t segments = 0;  // frames this message (or this dropped part) took
    std::int64_t first_segment_ns = 0;
    SegmentError segment_error = SegmentError::none;
    std::uint8_t segment_index = 0;  // index of the frame that showed the error
    bool message_lost = false;       // this event is the first of a message the reassembler dropped
    // Identity (complete messages that passed the CRC): the identifier the message's own type
    // and header address give (proto::can_id_for_message). A message that does not belong to
    // the identifier it came on was sent by another station than it claims: like a frame with
    // a wrong source MAC, the CAN transport drops it, and so does --summary.
    bool identity_checked = false;
    bool identity_ok = false;
    std::uint32_t expected_id = 0;
    proto::Error identity_error = proto::Error::ok;  // can_id_for_message failed (no identifier)
};

// The keyed tag of a message (docs/protocol.md §3.6-3.7), as tag_check.hpp judged it.
enum class TagVerdict : std::uint8_t {
    none,       // untagged and no key given, or the CRC failed (the trailer is not trusted)
    unchecked,  // tagged, no key given (vdc-dump without --auth-key)
    ok,         // checks with the key its role calls for
    bad,        // does not check: forged, altered, another sender's, an earlier session's
    no_key,     // session-keyed, and the capture holds no CONFIGURE of its session (or no acceptance)
    untagged,   // a key was given and the frame carries no tag
};
const char* tag_verdict_name(TagVerdict v);  // "ok", "bad", "no_key", ... (JSON)

struct TagInfo {
    bool tagged = false;  // AUTH_TAG set
    std::uint8_t key_id = 0;
    bool has_nonce = false;  // tag_length 32: the sender's nonce, then the tag
    proto::Nonce nonce{};
    std::vector<std::uint8_t> tag;  // the tag bytes (the trailer after the nonce)
    proto::KeyRole role = proto::KeyRole::bus;
    TagVerdict verdict = TagVerdict::none;
    std::string why;  // bad / no_key: what did not check or what is missing
};

struct DecodedFrame {
    std::int64_t timestamp_ns = 0;  // capture time, ns since the epoch (CAN: the last segment's)
    std::size_t captured = 0;       // bytes in the record (CAN: message bytes reassembled)
    std::size_t wire_length = 0;    // bytes on the wire (captured < wire: snaplen cut it)
    Link link = Link::ethernet;
    bool ethernet_ok = false;       // 14-byte header present
    proto::EthHeader eth;
    CanInfo can;                    // link == can
    bool is_vdc = false;            // EtherType is the configured one / a complete CAN message
    // vdc message. `header_read` when decode_message got past the fixed 16 bytes; the fields
    // are only trustworthy when crc_checked && crc_ok.
    bool header_read = false;
    bool type_known = false;
    proto::Header header;
    bool crc_checked = false;
    bool crc_ok = false;
    proto::Error error = proto::Error::ok;  // first failure (message or payload), ok if none
    // The whole vdc message (header to CRC) when the CRC checked: the tag check reads it again.
    std::vector<std::uint8_t> message;
    TagInfo tag;  // filled by TagChecker
    // Cyclic payloads.
    proto::Exchange exchange = proto::Exchange::A;
    bool cyclic = false;
    std::uint8_t first = 0;  // A_REQUEST, B, D
    std::uint8_t count = 0;
    std::vector<Package> packages;
    // Management payloads (exactly one is set when the type is a management type and it decoded).
    std::optional<proto::DiscoveryReply> discovery_reply;
    std::optional<proto::DescriptorReadRequest> descriptor_read_request;
    std::optional<proto::DescriptorReadReply> descriptor_read_reply;  // chunk points into chunk_text
    std::string chunk_text;
    std::optional<proto::Configure> configure;
    std::optional<proto::StateCommandCode> state_command;
    std::optional<proto::StatusReport> status_report;
    std::optional<proto::DiagnosticsReply> diagnostics_reply;
};

// The shared part: decode the vdc message `msg` (what follows the link layer) into `f`.
// `scales` are used for the compact16 fixed point; the profile comes from each header.
void decode_vdc_message(DecodedFrame& f, std::span<const std::uint8_t> msg, const proto::WireScales& scales);

// The Ethernet edge: one captured Ethernet frame.
DecodedFrame decode_frame(std::span<const std::uint8_t> bytes, std::size_t wire_length, std::int64_t timestamp_ns,
                          std::uint16_t ethertype, const proto::WireScales& scales);

const char* type_name(proto::MsgType t);
const char* state_name(unsigned state, bool master_frame);
// Master → module(s) types (their header status carries the master's state).
bool from_master(proto::MsgType t);

}  // namespace vdc::dump
