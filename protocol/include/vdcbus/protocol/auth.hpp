// The keyed authentication tag of a vdc message (docs/protocol.md §3.6-3.7, docs/security.md):
// keyed BLAKE2b with a 16-byte output over the header, the payload and the sender's identity
// on the bus (its MAC, or its CAN station), so a frame cannot be replayed as another sender's.
// The header's AUTH_TAG flag says a tag follows the payload, `tag_length` is 16 (or 32: the
// sender's 16-byte session nonce, then the tag), and flags bits 1-3 carry the key's id (0-7),
// so a receiver picks the key before it computes anything.
//
// Session keys (§3.7): CONFIGURE carries the master's nonce and the module's reply its own,
// both tagged with the bus key; from then on the session's frames are tagged with keys derived
// from the bus key and both nonces, so no frame of an earlier session checks in a later one.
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
constexpr std::size_t kNonceBytes = 16;
using Nonce = std::array<std::uint8_t, kNonceBytes>;

struct AuthKey {
    std::uint8_t id = 0;  // 0-7
    std::array<std::uint8_t, kAuthKeyBytes> bytes{};
};

constexpr std::uint8_t key_id_of(const Header& h) { return static_cast<std::uint8_t>((h.flags & kKeyIdMask) >> kKeyIdShift); }

// Tag the message of `length` bytes at the start of `buf` (an encoder's output, without a
// tag): sets AUTH_TAG, the key id and tag_length, appends the tag after the payload and
// recomputes the CRC (the old one is not checked: the caller's own encoder wrote it). With a
// `nonce`, the trailer is the nonce then the tag (tag_length 32), and the tag covers the nonce.
// Returns the new length (length + 16 or + 32), or buffer_too_small, bad_version, bad_length
// (the header's payload length does not give `length`), bad_tag (it already has a tag, or the
// key id is above 7).
Encoded add_auth_tag(std::span<std::uint8_t> buf, std::size_t length, const AuthKey& key,
                     std::span<const std::uint8_t> sender_identity, const Nonce* nonce = nullptr);

enum class AuthCheck : std::uint8_t {
    ok,
    no_tag,        // AUTH_TAG clear: an unauthenticated frame
    wrong_key_id,  // tagged with another key than the receiver's
    wrong_length,  // a tag that is neither 16 bytes nor a nonce and 16 bytes
    bad_tag,       // the tag does not match: forged, altered, or another sender's
};
const char* to_string(AuthCheck c) noexcept;

// Check the tag of `m` (decode_message's view of `message`, the same bytes) as sent by
// `sender_identity`, in constant time. A 32-byte trailer is a nonce and the tag over it too.
AuthCheck check_auth_tag(const MessageView& m, std::span<const std::uint8_t> message, const AuthKey& key,
                         std::span<const std::uint8_t> sender_identity) noexcept;

// The verdict on the last message checked through it, kept with the message's bytes, the key
// and the sender. A process hosting several module nodes (vdc-moduled --module 1-N) hands every
// node its own copy of each group frame (A_REQUEST, B, D), byte for byte the same: the tag is then
// computed once, not N times, on the one real-time thread that steps them all. A verdict is reused
// only for identical bytes, key and sender, so it is the verdict check_auth_tag would give. Fixed
// size, no allocation; not for use from two threads.
class TagMemo {
public:
    static constexpr std::size_t kMaxBytes = 1518;  // larger messages are checked, not kept
    AuthCheck check(const MessageView& m, std::span<const std::uint8_t> message, const AuthKey& key,
                    std::span<const std::uint8_t> sender_identity) noexcept;
    std::uint64_t reused() const noexcept { return reused_; }

private:
    std::array<std::uint8_t, kMaxBytes> bytes_{};
    std::size_t length_ = 0;  // 0: nothing kept
    AuthKey key_{};
    std::array<std::uint8_t, 8> sender_{};
    std::size_t sender_length_ = 0;
    AuthCheck verdict_ = AuthCheck::no_tag;
    std::uint64_t reused_ = 0;
};

// The sender's session nonce, when the trailer carries one (tag_length 32).
constexpr bool carries_nonce(const MessageView& m) { return m.tag.size() == kNonceBytes + kAuthTagBytes; }
Nonce nonce_of(const MessageView& m) noexcept;  // zeros when carries_nonce(m) is false

// Which key a tagged message is checked with (docs/protocol.md §3.7), from its header alone:
//   bus:    discovery and descriptor reads, CONFIGURE, and any STATE_COMMAND or STATUS_REPORT
//           whose trailer carries a nonce (the reply to CONFIGURE, and messages outside a session)
//   group:  what the master sends to all modules of the session: A_REQUEST, B, D, a broadcast
//           STATE_COMMAND
//   module: one module's traffic in the session: its A_REPLY, C_REPLY and STATUS_REPORTs, and
//           the master's STATE_COMMANDs to it
enum class KeyRole : std::uint8_t { bus, group, module };
KeyRole key_role(const Header& h) noexcept;
const char* to_string(KeyRole r) noexcept;

// The session's keys: BLAKE2b-256 keyed with the bus key over a label, the session id and the
// nonces (§3.7). They keep the bus key's id. The group key needs only the master's nonce (every
// module of the session checks the master's group frames with it); a module's key needs both, so
// neither side alone can make one that an earlier session's frames would check against.
AuthKey derive_group_key(const AuthKey& bus, std::uint16_t session, const Nonce& master) noexcept;
AuthKey derive_module_key(const AuthKey& bus, std::uint16_t session, const Nonce& master,
                          const Nonce& module) noexcept;
// A fresh nonce from a random `seed` (drawn once at start-up), a counter that never repeats
// within the seed's life and the time: BLAKE2b-128 keyed with the seed over both. Lets an
// I/O-free core make a new nonce per CONFIGURE without reading a random source; the time keeps
// two nodes made from one seed (a spare built from its position's recipe) from repeating one.
Nonce derive_nonce(const Nonce& seed, std::uint64_t counter, std::int64_t time_ns) noexcept;

}  // namespace vdc::proto
