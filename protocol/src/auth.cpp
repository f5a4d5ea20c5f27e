#include "vdcbus/protocol/auth.hpp"

#include <sodium.h>

#include <algorithm>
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

// BLAKE2b keyed with `key` over `label` ‖ session (big-endian) ‖ the nonces, `out_len` bytes.
void derive(const std::uint8_t* key, std::size_t key_len, const char* label, std::uint16_t session,
            std::span<const Nonce> nonces, std::uint8_t* out, std::size_t out_len) {
    crypto_generichash_state st;
    crypto_generichash_init(&st, key, key_len, out_len);
    crypto_generichash_update(&st, reinterpret_cast<const unsigned char*>(label), std::strlen(label));
    const std::uint8_t s[2] = {static_cast<std::uint8_t>(session >> 8), static_cast<std::uint8_t>(session)};
    crypto_generichash_update(&st, s, 2);
    for (const Nonce& n : nonces) crypto_generichash_update(&st, n.data(), n.size());
    crypto_generichash_final(&st, out, out_len);
}

}  // namespace

const char* to_string(KeyRole r) noexcept {
    switch (r) {
        case KeyRole::bus: return "bus";
        case KeyRole::group: return "group";
        case KeyRole::module: return "module";
    }
    return "?";
}

KeyRole key_role(const Header& h) noexcept {
    const bool nonce = h.tag_length == kNonceBytes + kAuthTagBytes;
    switch (h.type) {
        case MsgType::a_request:
        case MsgType::b:
        case MsgType::d: return KeyRole::group;
        case MsgType::a_reply:
        case MsgType::c_reply: return KeyRole::module;
        case MsgType::state_command:
            if (nonce) return KeyRole::bus;
            return h.address == kBroadcast ? KeyRole::group : KeyRole::module;
        case MsgType::status_report: return nonce ? KeyRole::bus : KeyRole::module;
        case MsgType::discovery_request:
        case MsgType::discovery_reply:
        case MsgType::descriptor_read_request:
        case MsgType::descriptor_read_reply:
        case MsgType::configure:
        case MsgType::diagnostics_request:
        case MsgType::diagnostics_reply: break;
    }
    return KeyRole::bus;
}

Nonce nonce_of(const MessageView& m) noexcept {
    Nonce n{};
    if (carries_nonce(m)) std::memcpy(n.data(), m.tag.data(), kNonceBytes);
    return n;
}

AuthKey derive_group_key(const AuthKey& bus, std::uint16_t session, const Nonce& master) noexcept {
    AuthKey k;
    k.id = bus.id;
    const Nonce n[1] = {master};
    derive(bus.bytes.data(), bus.bytes.size(), "vdcbus group key", session, n, k.bytes.data(), k.bytes.size());
    return k;
}

AuthKey derive_module_key(const AuthKey& bus, std::uint16_t session, const Nonce& master,
                          const Nonce& module) noexcept {
    AuthKey k;
    k.id = bus.id;
    const Nonce n[2] = {master, module};
    derive(bus.bytes.data(), bus.bytes.size(), "vdcbus module key", session, n, k.bytes.data(), k.bytes.size());
    return k;
}

Nonce derive_nonce(const Nonce& seed, std::uint64_t counter, std::int64_t time_ns) noexcept {
    Nonce out{};
    std::uint8_t c[16];
    const auto t = static_cast<std::uint64_t>(time_ns);
    for (int i = 0; i < 8; ++i) {
        c[i] = static_cast<std::uint8_t>(counter >> (56 - 8 * i));
        c[8 + i] = static_cast<std::uint8_t>(t >> (56 - 8 * i));
    }
    crypto_generichash(out.data(), out.size(), c, sizeof c, seed.data(), seed.size());
    return out;
}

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
                     std::span<const std::uint8_t> sender_identity, const Nonce* nonce) {
    // The sender's own encoder just wrote (and sealed) the message: read its lengths from the
    // header instead of checking the CRC again, which is recomputed below anyway.
    if (length > buf.size() || length < message_length(0)) return {0, 0, Error::buffer_too_small};
    if (buf[0] != kVersion) return {0, 0, Error::bad_version};
    const std::size_t payload = (std::size_t{buf[12]} << 8) | buf[13];
    if (buf[15] != 0 || (buf[2] & kFlagAuthTag) != 0 || key.id > kMaxKeyId) return {0, 0, Error::bad_tag};
    if (message_length(payload) != length) return {0, 0, Error::bad_length};
    const std::size_t n = nonce != nullptr ? kNonceBytes : 0;
    const std::size_t body = kHeaderBytes + payload + n;  // what the tag covers
    const std::size_t out_len = message_length(payload, n + kAuthTagBytes);
    if (buf.size() < out_len) return {0, 0, Error::buffer_too_small};
    buf[2] = static_cast<std::uint8_t>((buf[2] & ~kKeyIdMask) | kFlagAuthTag | (key.id << kKeyIdShift));
    buf[15] = static_cast<std::uint8_t>(n + kAuthTagBytes);
    if (nonce != nullptr) std::memcpy(buf.data() + kHeaderBytes + payload, nonce->data(), kNonceBytes);
    compute_tag(buf.first(body), key, sender_identity, buf.data() + body);
    const std::uint32_t crc = crc32c(buf.first(body + kAuthTagBytes));
    for (int i = 0; i < 4; ++i) buf[body + kAuthTagBytes + i] = static_cast<std::uint8_t>(crc >> (24 - 8 * i));
    return {out_len, 0, Error::ok};
}

AuthCheck check_auth_tag(const MessageView& m, std::span<const std::uint8_t> message, const AuthKey& key,
                         std::span<const std::uint8_t> sender_identity) noexcept {
    if ((m.header.flags & kFlagAuthTag) == 0) return AuthCheck::no_tag;
    if (key_id_of(m.header) != key.id) return AuthCheck::wrong_key_id;
    if (m.tag.size() != kAuthTagBytes && !carries_nonce(m)) return AuthCheck::wrong_length;
    const std::size_t body = kHeaderBytes + m.header.payload_length + (m.tag.size() - kAuthTagBytes);
    if (message.size() < body + kAuthTagBytes) return AuthCheck::wrong_length;
    std::array<std::uint8_t, kAuthTagBytes> want{};
    compute_tag(message.first(body), key, sender_identity, want.data());
    return sodium_memcmp(want.data(), m.tag.data() + (m.tag.size() - kAuthTagBytes), kAuthTagBytes) == 0
               ? AuthCheck::ok
               : AuthCheck::bad_tag;
}

AuthCheck TagMemo::check(const MessageView& m, std::span<const std::uint8_t> message, const AuthKey& key,
                         std::span<const std::uint8_t> sender_identity) noexcept {
    const std::span<const std::uint8_t> msg = message.first(std::min(m.length, message.size()));
    const bool same = length_ != 0 && msg.size() == length_ && key.id == key_.id &&
                      sodium_memcmp(key.bytes.data(), key_.bytes.data(), kAuthKeyBytes) == 0 &&
                      sender_identity.size() == sender_length_ &&
                      std::memcmp(sender_identity.data(), sender_.data(), sender_length_) == 0 &&
                      std::memcmp(msg.data(), bytes_.data(), length_) == 0;
    if (same) {
        ++reused_;
        return verdict_;
    }
    const AuthCheck c = check_auth_tag(m, message, key, sender_identity);
    if (msg.size() <= bytes_.size() && sender_identity.size() <= sender_.size()) {
        std::memcpy(bytes_.data(), msg.data(), msg.size());
        length_ = msg.size();
        key_ = key;
        std::memcpy(sender_.data(), sender_identity.data(), sender_identity.size());
        sender_length_ = sender_identity.size();
        verdict_ = c;
    } else {
        length_ = 0;
    }
    return c;
}

}  // namespace vdc::proto
