// The master's half of the session keys (docs/protocol.md §3.7), for tests that play the
// master with the codec's encoders: tags each message with the key its header calls for, as
// vdc-master does, and learns a module's key from that module's acceptance of CONFIGURE.
#pragma once
#include <gtest/gtest.h>

#include <array>
#include <cstdint>
#include <optional>
#include <span>

#include "vdcbus/protocol/auth.hpp"
#include "vdcbus/protocol/management.hpp"

namespace vdc::test {

struct SessionTagger {
    proto::AuthKey bus{};
    proto::Nonce master_nonce{};
    std::array<std::uint8_t, 6> master_id{};
    std::uint16_t session = 0;
    std::optional<proto::AuthKey> module;  // once learnt

    proto::AuthKey group() const { return proto::derive_group_key(bus, session, master_nonce); }

    // Tag the message of `length` bytes in `buf` by its type's key role; with `key` given, with
    // that key instead (a forger's, or an earlier session's).
    proto::Encoded tag(std::span<std::uint8_t> buf, std::size_t length,
                       const std::optional<proto::AuthKey>& key = std::nullopt) const {
        proto::Header h;
        h.type = static_cast<proto::MsgType>(buf[1]);
        h.address = buf[3];
        const proto::KeyRole role = proto::key_role(h);
        if (key) return proto::add_auth_tag(buf, length, *key, master_id);
        if (role == proto::KeyRole::group) return proto::add_auth_tag(buf, length, group(), master_id);
        if (role == proto::KeyRole::module && module) return proto::add_auth_tag(buf, length, *module, master_id);
        const bool nonce = h.type == proto::MsgType::configure || h.type == proto::MsgType::state_command;
        return proto::add_auth_tag(buf, length, bus, master_id, nonce ? &master_nonce : nullptr);
    }

    // `reply` is the module's answer to CONFIGURE from station `module_id`: check its bus-key
    // tag, and if it accepted, derive its key from the nonce it carries. False otherwise.
    bool learn(std::span<const std::uint8_t> reply, std::span<const std::uint8_t> module_id) {
        const auto v = proto::decode_message(reply);
        if (!v.ok() || !proto::carries_nonce(v.value)) return false;
        if (proto::check_auth_tag(v.value, reply, bus, module_id) != proto::AuthCheck::ok) return false;
        const auto r = proto::decode_status_report(v.value);
        if (!r.ok() || r.value.body.reason != proto::ReportReason::configure_reply ||
            r.value.body.result != proto::ReportResult::accepted)
            return false;
        module = proto::derive_module_key(bus, session, master_nonce, proto::nonce_of(v.value));
        return true;
    }
};

}  // namespace vdc::test
