// The keyed authentication tag of a vdc message (docs/protocol.md §3.6, docs/security.md):
// keyed BLAKE2b with a 16-byte output over the header, the payload and the sender's identity
// on the bus (its MAC, or its CAN station), so a frame cannot be replayed as another sender's.
// The header's AUTH_TAG flag says a tag follows the payload, `tag_length` is 16, and flags bits
// 1-3 carry the key's id (0-7), so a receiver picks the key before it computes anything.
//
// Both functions work on whole encoded messages and leave the typed encoders and decoders as
// they are: a sender encodes, then add_auth_tag; a receiver runs decode_message (the CRC), then
// check_auth_tag, and only then the payload decoders. No allocation (libsodium's state lives
// on the stack).
#pragma once
#include <array>
#include <cstddef>
#include <cstdint>
#include <span>

#include "vdcbus/protocol/error.hpp"
#include "vdcbus/protocol/message.hpp"

namespace vdc::proto {

constexpr std::size_t kAuthKeyBytes = 32;
constexpr std::size_t kAuthTagBytes = 16;
constexpr std::uint8_t kKeyIdShift = 1;
constexpr std::uint8_t kKeyIdMask = 0x0E;  // flags bits 1-3
constexpr std::uint8_t kMaxKeyId = 7;

struct AuthKey {
    std::uint8_t id = 0;  // 0-7
    std::array<std::uint8_t, kAuthKeyBytes> bytes{};
};

constexpr std::uint8_t key_id_of(const Header& h) { return static_cast<std::uint8_t>((h.flags & kKeyIdMask) >> kKeyIdShift); }

// Tag the message of `length` bytes at the start of `buf` (an encoder's output, without a
// tag): sets AUTH_TAG, the key id and tag_length, appends the tag after the payload and
// recomputes the CRC (the old one is not checked: the caller's own encoder wrote it). Returns
// the new length (length + 16), or buffer_too_small, bad_version, bad_length (the header's
// payload length does not give `length`), bad_tag (it already has a tag, or the key id is
// above 7).
Encoded add_auth_tag(std::span<std::uint8_t> buf, std::size_t length, const AuthKey& key,
                     std::span<const std::uint8_t> sender_identity);

enum class AuthCheck : std::uint8_t {
    ok,
    no_tag,        // AUTH_TAG clear: an unauthenticated frame
    wrong_key_id,  // tagged with another key than the receiver's
    wrong_length,  // a tag that is not 16 bytes
    bad_tag,       // the tag does not match: forged, altered, or another sender's
};
const char* to_string(AuthCheck c) noexcept;

// Check the tag of `m` (decode_message's view of `message`, the same bytes) as sent by
// `sender_identity`, in constant time.
AuthCheck check_auth_tag(const MessageView& m, std::span<const std::uint8_t> message, const AuthKey& key,
                         std::span<const std::uint8_t> sender_identity) noexcept;

}  // namespace vdc::proto
