// Communications A-D on the wire (seed Section IV-A Steps 1, 3, 5, 7; docs/protocol.md §4).
// Master: encode_a_request, decode_a_reply, encode_b, decode_c_reply, encode_d.
// Module: decode_a_request, encode_a_reply, decode_b_for, encode_c_reply, decode_d_for.
// B triggers C: there is no C request. Pure: no I/O, no allocation.
#pragma once
#include <cstddef>
#include <cstdint>
#include <span>

#include "vdcbus/core/communication.hpp"
#include "vdcbus/protocol/config.hpp"
#include "vdcbus/protocol/error.hpp"
#include "vdcbus/protocol/message.hpp"

namespace vdc::proto {

// Per-module package status bits (docs/protocol.md §4.1).
constexpr std::uint8_t kPkgSaturated = 0x01;
constexpr std::uint8_t kPkgFault = 0x02;
constexpr std::uint8_t kPkgEnabled = 0x04;
constexpr std::size_t kPackageHeaderBytes = 2;  // address, status
constexpr std::size_t kRangeBytes = 2;          // first, count (A_REQUEST, B, D)

enum class Exchange : std::uint8_t { A, B, C, D };

// One module's package in bytes, including its 2-byte header.
constexpr std::size_t package_bytes(Exchange x, Profile p) {
    const bool c16 = p == Profile::compact16;
    switch (x) {
        case Exchange::A: return kPackageHeaderBytes + (c16 ? 3 : 8);
        case Exchange::B: return kPackageHeaderBytes + (c16 ? 16 * 2 : 23 * 4);
        case Exchange::C: return kPackageHeaderBytes + (c16 ? 6 * 2 : 6 * 4);
        case Exchange::D: return kPackageHeaderBytes + (c16 ? 2 : 4);
    }
    return 0;
}
// Most B or D packages one message may carry within the Ethernet MTU.
std::size_t max_packages_per_message(Exchange x, Profile p, std::size_t tag_bytes = 0);

struct ARequest {
    Header header;
    std::uint8_t first = 1;
    std::uint8_t count = 0;
};
struct AReply {
    Header header;
    std::uint8_t address = 0;
    std::uint8_t status = 0;
    CommA value;
};
struct BPackage {
    Header header;
    std::uint8_t address = 0;
    std::uint8_t status = 0;
    CommB value;
};
struct CReply {
    Header header;
    std::uint8_t address = 0;
    std::uint8_t status = 0;
    CommC value;
};
struct DPackage {
    Header header;
    std::uint8_t address = 0;
    std::uint8_t status = 0;
    CommD value;
};

// ---- master side ----
// Modules first … first+count-1 are to reply with A_REPLY.
Encoded encode_a_request(std::span<std::uint8_t> out, const ProtocolConfig& cfg, const MessageContext& ctx,
                         std::uint8_t first, std::uint8_t count);
Decoded<AReply> decode_a_reply(std::span<const std::uint8_t> msg, const ProtocolConfig& cfg);
// values[j] is for module first + j. Split past max_packages_per_message by calling again.
Encoded encode_b(std::span<std::uint8_t> out, const ProtocolConfig& cfg, const MessageContext& ctx,
                 std::uint8_t first, std::span<const CommB> values);
Decoded<CReply> decode_c_reply(std::span<const std::uint8_t> msg, const ProtocolConfig& cfg);
Encoded encode_d(std::span<std::uint8_t> out, const ProtocolConfig& cfg, const MessageContext& ctx,
                 std::uint8_t first, std::span<const CommD> values);

// ---- module side ----
Decoded<ARequest> decode_a_request(std::span<const std::uint8_t> msg, const ProtocolConfig& cfg);
// `status`: kPkgFault / kPkgEnabled as the module sees itself; kPkgSaturated is added by the encoder.
Encoded encode_a_reply(std::span<std::uint8_t> out, const ProtocolConfig& cfg, const MessageContext& ctx,
                       std::uint8_t address, std::uint8_t status, const CommA& value);
// The package for `address`, or not_addressed when this frame carries other modules.
Decoded<BPackage> decode_b_for(std::span<const std::uint8_t> msg, const ProtocolConfig& cfg, std::uint8_t address);
Encoded encode_c_reply(std::span<std::uint8_t> out, const ProtocolConfig& cfg, const MessageContext& ctx,
                       std::uint8_t address, std::uint8_t status, const CommC& value);
Decoded<DPackage> decode_d_for(std::span<const std::uint8_t> msg, const ProtocolConfig& cfg, std::uint8_t address);

// ---- whole frames (tools, tests, monitors): every package, all addresses checked ----
// Writes min(count, out.size()) packages; value = count in the frame.
Decoded<std::size_t> decode_b_all(std::span<const std::uint8_t> msg, const ProtocolConfig& cfg, std::span<BPackage> out);
Decoded<std::size_t> decode_d_all(std::span<const std::uint8_t> msg, const ProtocolConfig& cfg, std::span<DPackage> out);

}  // namespace vdc::proto
