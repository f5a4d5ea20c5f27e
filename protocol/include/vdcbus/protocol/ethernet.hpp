// The 14-byte Ethernet II header and the minimum-frame padding (docs/protocol.md §2), so the
// transports only send and receive bytes.
#pragma once
#include <array>
#include <cstddef>
#include <cstdint>
#include <span>

#include "vdcbus/protocol/error.hpp"

namespace vdc::proto {

using MacAddress = std::array<std::uint8_t, 6>;

constexpr std::size_t kEthHeaderBytes = 14;
constexpr std::size_t kEthMinPayload = 46;   // payload is padded up to this (64-byte frame with FCS)
constexpr std::size_t kEthMaxPayload = 1500; // MTU
constexpr std::size_t kEthMaxFrame = kEthHeaderBytes + kEthMaxPayload;  // without FCS

struct EthHeader {
    MacAddress dst{};
    MacAddress src{};
    std::uint16_t ethertype = 0x88B5;
};

constexpr bool is_multicast(const MacAddress& m) { return (m[0] & 0x01u) != 0; }
constexpr bool is_locally_administered(const MacAddress& m) { return (m[0] & 0x02u) != 0; }

// Write the header into out[0..14). Returns bytes written or buffer_too_small.
Encoded write_eth_header(std::span<std::uint8_t> out, const EthHeader& h);
// Parse out[0..14); bad_ethertype when `expected_ethertype` differs.
Decoded<EthHeader> parse_eth_header(std::span<const std::uint8_t> frame, std::uint16_t expected_ethertype);

// Frame length for a vdc message of `message_bytes`: 14 + max(46, message_bytes), no FCS.
constexpr std::size_t eth_frame_length(std::size_t message_bytes) {
    return kEthHeaderBytes + (message_bytes < kEthMinPayload ? kEthMinPayload : message_bytes);
}

// Complete a frame whose vdc message already sits at frame[14..14+message_bytes): write the
// header and zero the padding. Returns the frame length to send.
Encoded finish_eth_frame(std::span<std::uint8_t> frame, const EthHeader& h, std::size_t message_bytes);

// The vdc message part of a received frame (after the header; may include padding).
inline std::span<const std::uint8_t> eth_payload(std::span<const std::uint8_t> frame) {
    return frame.size() > kEthHeaderBytes ? frame.subspan(kEthHeaderBytes) : std::span<const std::uint8_t>{};
}

}  // namespace vdc::proto
