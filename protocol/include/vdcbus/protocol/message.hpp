// The vdc message frame common to every type and bus: 16-byte header, payload, optional
// authentication tag, CRC-32C (docs/protocol.md §3).
#pragma once
#include <cstddef>
#include <cstdint>
#include <span>

#include "vdcbus/protocol/config.hpp"
#include "vdcbus/protocol/error.hpp"

namespace vdc::proto {

constexpr std::uint8_t kVersion = 1;
constexpr std::size_t kHeaderBytes = 16;
constexpr std::size_t kCrcBytes = 4;
constexpr std::uint8_t kBroadcast = 0xFF;     // address: all modules
constexpr std::uint8_t kUnconfigured = 0x00;  // address of a module before CONFIGURE
constexpr std::uint8_t kMaxModuleAddress = 0xFE;

enum class MsgType : std::uint8_t {
    a_request = 0x01,
    a_reply = 0x02,
    b = 0x03,
    c_reply = 0x04,
    d = 0x05,
    discovery_request = 0x10,
    discovery_reply = 0x11,
    descriptor_read_request = 0x12,
    descriptor_read_reply = 0x13,
    configure = 0x14,
    state_command = 0x15,
    status_report = 0x16,
    diagnostics_request = 0x17,
    diagnostics_reply = 0x18,
};
bool is_known_type(std::uint8_t t);

// Header flags.
constexpr std::uint8_t kFlagAuthTag = 0x01;
// Header status bits (docs/protocol.md §3.5).
constexpr std::uint16_t kStatusStateMask = 0x0007;
constexpr std::uint16_t kStatusFault = 0x0008;
constexpr std::uint16_t kStatusSaturated = 0x0010;

struct Header {
    std::uint8_t version = kVersion;
    MsgType type = MsgType::a_request;
    std::uint8_t flags = 0;
    std::uint8_t address = kBroadcast;
    std::uint32_t cycle = 0;
    std::uint16_t session = 0;
    std::uint16_t status = 0;
    std::uint16_t payload_length = 0;
    Profile profile = Profile::compact16;
    std::uint8_t tag_length = 0;
};

// What the sender supplies for a message's header (the type, profile and lengths come from
// the encoder). The tag, if any, is opaque bytes (≤ 255).
struct MessageContext {
    std::uint32_t cycle = 0;
    std::uint16_t session = 0;
    std::uint16_t status = 0;
    std::span<const std::uint8_t> auth_tag{};
};

// A checked message: header plus views of its payload and tag into the input buffer.
struct MessageView {
    Header header;
    std::span<const std::uint8_t> payload;
    std::span<const std::uint8_t> tag;
    std::size_t length = 0;  // 16 + P + T + 4 (bytes after this are padding)
};

// Check header, lengths and CRC of the message at the start of `bytes` (trailing padding
// allowed). Never reads outside `bytes`.
Decoded<MessageView> decode_message(std::span<const std::uint8_t> bytes);

// Message length for a payload of `payload_bytes` and a tag of `tag_bytes`.
constexpr std::size_t message_length(std::size_t payload_bytes, std::size_t tag_bytes = 0) {
    return kHeaderBytes + payload_bytes + tag_bytes + kCrcBytes;
}

// Serial-number comparison of cycle counters (RFC 1982): a newer than b.
constexpr bool cycle_newer(std::uint32_t a, std::uint32_t b) {
    return static_cast<std::int32_t>(a - b) > 0;
}

namespace detail {
// Write header (payload_length = `payload_bytes`) into out; the caller then writes exactly
// payload_bytes at out[16..) and calls seal_message. Returns buffer_too_small or bad_tag.
Error begin_message(std::span<std::uint8_t> out, MsgType type, std::uint8_t address, Profile profile,
                    const MessageContext& ctx, std::size_t payload_bytes);
// OR `extra_status` into the header status (e.g. SATURATED, known only after the payload),
// append the tag and the CRC; returns the message length.
std::size_t seal_message(std::span<std::uint8_t> out, std::size_t payload_bytes, const MessageContext& ctx,
                         std::uint16_t extra_status = 0);
}  // namespace detail

}  // namespace vdc::proto
