#include "vdcbus/protocol/auth.hpp"

#include <sodium.h>

#include <cstring>

#include "vdcbus/protocol/crc32c.hpp"

namespace vdc::proto {

namespace {

// BLAKE2b-128 keyed with `key` over header ‖ payload ‖ identity.
void compute_tag(std::span<const std::uint8_t> header_and_payload, const AuthKey& key,
                 std::span<const std::uint8_t> identity, std::uint8_t* out) {
    crypto_generichash_state st;
    crypto_generichash_init(&st, key.bytes.data(), key.bytes.size(), kAuthTagBytes);
    crypto_generichash_update(&st, header_and_payload.data(), header_and_payload.size());
    crypto_generichash_update(&st, identity.data(), identity.size());
    crypto_generichash_final(&st, out, kAuthTagBytes);
}

}  // namespace

const char* to_string(AuthCheck c) noexcept {
    switch (c) {
        case AuthCheck::ok: return "ok";
        case AuthCheck::no_tag: return "no tag";
        case AuthCheck::wrong_key_id: return "wrong key id";
        case AuthCheck::wrong_length: return "wrong tag length";
        case AuthCheck::bad_tag: return "bad tag";
    }
    return "?";
}

Encoded add_auth_tag(std::span<std::uint8_t> buf, std::size_t length, const AuthKey& key,
                     std::span<const std::uint8_t> sender_identity) {
    // The sender's own encoder just wrote (and sealed) the message: read its lengths from the
    // header instead of checking the CRC again, which is recomputed below anyway.
    if (length > buf.size() || length < message_length(0)) return {0, 0, Error::buffer_too_small};
    if (buf[0] != kVersion) return {0, 0, Error::bad_version};
    const std::size_t payload = (std::size_t{buf[12]} << 8) | buf[13];
    if (buf[15] != 0 || (buf[2] & kFlagAuthTag) != 0 || key.id > kMaxKeyId) return {0, 0, Error::bad_tag};
    if (message_length(payload) != length) return {0, 0, Error::bad_length};
    const std::size_t body = kHeaderBytes + payload;
    const std::size_t out_len = message_length(payload, kAuthTagBytes);
    if (buf.size() < out_len) return {0, 0, Error::buffer_too_small};
    buf[2] = static_cast<std::uint8_t>((buf[2] & ~kKeyIdMask) | kFlagAuthTag | (key.id << kKeyIdShift));
    buf[15] = static_cast<std::uint8_t>(kAuthTagBytes);
    compute_tag(buf.first(body), key, sender_identity, buf.data() + body);
    const std::uint32_t crc = crc32c(buf.first(body + kAuthTagBytes));
    for (int i = 0; i < 4; ++i) buf[body + kAuthTagBytes + i] = static_cast<std::uint8_t>(crc >> (24 - 8 * i));
    return {out_len, 0, Error::ok};
}

AuthCheck check_auth_tag(const MessageView& m, std::span<const std::uint8_t> message, const AuthKey& key,
                         std::span<const std::uint8_t> sender_identity) noexcept {
    if ((m.header.flags & kFlagAuthTag) == 0) return AuthCheck::no_tag;
    if (key_id_of(m.header) != key.id) return AuthCheck::wrong_key_id;
    if (m.tag.size() != kAuthTagBytes) return AuthCheck::wrong_length;
    const std::size_t body = kHeaderBytes + m.header.payload_length;
    if (message.size() < body + kAuthTagBytes) return AuthCheck::wrong_length;
    std::array<std::uint8_t, kAuthTagBytes> want{};
    compute_tag(message.first(body), key, sender_identity, want.data());
    return sodium_memcmp(want.data(), m.tag.data(), kAuthTagBytes) == 0 ? AuthCheck::ok : AuthCheck::bad_tag;
}

}  // namespace vdc::proto
