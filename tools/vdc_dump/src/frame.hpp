// One captured Ethernet frame decoded with the protocol library's decoders (no second
// decoder here): the 14-byte Ethernet header, the vdc message header, then the payload by
// type for the profile in the header. Pure: no I/O, no clock.
#pragma once
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "vdcbus/core/communication.hpp"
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

struct DecodedFrame {
    std::int64_t timestamp_ns = 0;  // capture time, ns since the epoch
    std::size_t captured = 0;       // bytes in the record
    std::size_t wire_length = 0;    // bytes on the wire (captured < wire: snaplen cut it)
    bool ethernet_ok = false;       // 14-byte header present
    proto::EthHeader eth;
    bool is_vdc = false;            // EtherType is the configured one
    // vdc message. `header_read` when decode_message got past the fixed 16 bytes; the fields
    // are only trustworthy when crc_checked && crc_ok.
    bool header_read = false;
    bool type_known = false;
    proto::Header header;
    bool crc_checked = false;
    bool crc_ok = false;
    proto::Error error = proto::Error::ok;  // first failure (message or payload), ok if none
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
};

// `scales` are used for the compact16 fixed point; the profile comes from each header.
DecodedFrame decode_frame(std::span<const std::uint8_t> bytes, std::size_t wire_length, std::int64_t timestamp_ns,
                          std::uint16_t ethertype, const proto::WireScales& scales);

const char* type_name(proto::MsgType t);
const char* state_name(unsigned state, bool master_frame);
// Master → module(s) types (their header status carries the master's state).
bool from_master(proto::MsgType t);

}  // namespace vdc::dump
