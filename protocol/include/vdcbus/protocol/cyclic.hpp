// Communications A-D on the wire (seed Section IV-A Steps 1, 3, 5, 7; docs/protocol.md §4).
// Master: encode_a_request, decode_a_reply, encode_b, decode_c_reply, encode_d (VDC) or
// encode_d_joint_torque (ctc/pid baselines). Module: decode_a_request, encode_a_reply,
// decode_b_for, encode_c_reply, decode_d_for or decode_d_joint_torque_for.
// B triggers C: there is no C request. Pure: no I/O, no allocation.
//
// Every decoder comes in two forms. The MessageView form takes what decode_message returned
// and does not compute the CRC again: a receiver calls decode_message once to switch on the
// type and hands the view on, so each frame's CRC is computed once. The byte-span form is
// decode_message followed by the view form (same result, for callers holding only bytes).
#pragma once
#include <cstddef>
#include <cstdint>
#include <span>

#include "vdcbus/core/communication.hpp"
#include "vdcbus/protocol/config.hpp"
#include "vdcbus/protocol/error.hpp"
#include "vdcbus/protocol/ethernet.hpp"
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
// Most B or D packages one message of at most `max_message_bytes` may carry (header, range,
// packages, tag, CRC; capped at 254 addresses). Pass the transport's drv::Transport::max_payload()
// (the interface MTU on raw Ethernet, 64 on CAN FD) so the same split works on any bus. The
// default is the raw-Ethernet 1500-byte MTU. Returns 0 when not even one package fits: the
// caller must treat 0 as "this transport cannot carry B/D", not loop on it.
std::size_t max_packages_per_message(Exchange x, Profile p, std::size_t tag_bytes = 0,
                                     std::size_t max_message_bytes = kEthMaxPayload);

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

// The ctc/pid baselines (module --controller torque) send each module its joint torque τ_k in
// D instead of VDC's projection torque D_k (CommD, seed eq. 18). A D package is one scaled
// torque value either way, at the `torque` scale, so both encodings give identical bytes; the
// separate type only keeps the two meanings apart in code. Master: encode_d_joint_torque;
// module: decode_d_joint_torque_for.
struct JointTorqueCommand {
    double joint_torque = 0.0;  // τ_k, N·m, applied as is (after the module's torque limit)
};
struct DJointTorque {
    Header header;
    std::uint8_t address = 0;
    std::uint8_t status = 0;
    JointTorqueCommand value;
};

// ---- master side ----
// Modules first … first+count-1 are to reply with A_REPLY.
Encoded encode_a_request(std::span<std::uint8_t> out, const ProtocolConfig& cfg, const MessageContext& ctx,
                         std::uint8_t first, std::uint8_t count);
Decoded<AReply> decode_a_reply(const MessageView& msg, const ProtocolConfig& cfg);
Decoded<AReply> decode_a_reply(std::span<const std::uint8_t> msg, const ProtocolConfig& cfg);
// values[j] is for module first + j. Split past max_packages_per_message by calling again.
Encoded encode_b(std::span<std::uint8_t> out, const ProtocolConfig& cfg, const MessageContext& ctx,
                 std::uint8_t first, std::span<const CommB> values);
Decoded<CReply> decode_c_reply(const MessageView& msg, const ProtocolConfig& cfg);
Decoded<CReply> decode_c_reply(std::span<const std::uint8_t> msg, const ProtocolConfig& cfg);
// VDC Step 7: the projection torques D_k.
Encoded encode_d(std::span<std::uint8_t> out, const ProtocolConfig& cfg, const MessageContext& ctx,
                 std::uint8_t first, std::span<const CommD> values);
// ctc/pid baselines: the joint torques τ_k (same bytes as encode_d with D_k = τ_k).
Encoded encode_d_joint_torque(std::span<std::uint8_t> out, const ProtocolConfig& cfg, const MessageContext& ctx,
                              std::uint8_t first, std::span<const JointTorqueCommand> values);

// ---- module side ----
Decoded<ARequest> decode_a_request(const MessageView& msg, const ProtocolConfig& cfg);
Decoded<ARequest> decode_a_request(std::span<const std::uint8_t> msg, const ProtocolConfig& cfg);
// `status`: kPkgFault / kPkgEnabled as the module sees itself; kPkgSaturated is added by the encoder.
Encoded encode_a_reply(std::span<std::uint8_t> out, const ProtocolConfig& cfg, const MessageContext& ctx,
                       std::uint8_t address, std::uint8_t status, const CommA& value);
// The package for `address`, or not_addressed when this frame carries other modules.
Decoded<BPackage> decode_b_for(const MessageView& msg, const ProtocolConfig& cfg, std::uint8_t address);
Decoded<BPackage> decode_b_for(std::span<const std::uint8_t> msg, const ProtocolConfig& cfg, std::uint8_t address);
Encoded encode_c_reply(std::span<std::uint8_t> out, const ProtocolConfig& cfg, const MessageContext& ctx,
                       std::uint8_t address, std::uint8_t status, const CommC& value);
Decoded<DPackage> decode_d_for(const MessageView& msg, const ProtocolConfig& cfg, std::uint8_t address);
Decoded<DPackage> decode_d_for(std::span<const std::uint8_t> msg, const ProtocolConfig& cfg, std::uint8_t address);
// Torque mode: the package for `address` read as the joint torque τ_k.
Decoded<DJointTorque> decode_d_joint_torque_for(const MessageView& msg, const ProtocolConfig& cfg,
                                                std::uint8_t address);
Decoded<DJointTorque> decode_d_joint_torque_for(std::span<const std::uint8_t> msg, const ProtocolConfig& cfg,
                                                std::uint8_t address);

// ---- whole frames (tools, tests, monitors): every package, all addresses checked ----
// Writes min(count, out.size()) packages; value = count in the frame.
Decoded<std::size_t> decode_b_all(const MessageView& msg, const ProtocolConfig& cfg, std::span<BPackage> out);
Decoded<std::size_t> decode_b_all(std::span<const std::uint8_t> msg, const ProtocolConfig& cfg, std::span<BPackage> out);
Decoded<std::size_t> decode_d_all(const MessageView& msg, const ProtocolConfig& cfg, std::span<DPackage> out);
Decoded<std::size_t> decode_d_all(std::span<const std::uint8_t> msg, const ProtocolConfig& cfg, std::span<DPackage> out);

}  // namespace vdc::proto
