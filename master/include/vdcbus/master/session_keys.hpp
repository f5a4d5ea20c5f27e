// The master's session keys (docs/protocol.md §3.7, docs/security.md): the group key of its
// session, which tags what it sends to all modules (A_REQUEST, B, D), and one key per module
// station, learnt from the nonce in that module's acceptance of CONFIGURE, which tags the
// master's state commands to it and checks the module's replies and reports. Each station's
// entry also keeps the last management sequence its reports carried: a report must move it
// forward. Fixed capacity, no allocation: a spare learnt during recovery overwrites the oldest
// entry once every position and spare slot is taken.
#pragma once
#include <array>
#include <cstddef>
#include <cstdint>

#include "vdcbus/drivers/transport.hpp"
#include "vdcbus/master/limits.hpp"
#include "vdcbus/protocol/auth.hpp"

namespace vdc::master {

struct StationKey {
    drv::Address station{};
    proto::AuthKey key{};
    std::uint32_t sequence = 0;  // of the station's last accepted report
};

class SessionKeys {
public:
    // A new session: the group key from the bus key, the session id and the master's nonce.
    void start(const proto::AuthKey& bus, std::uint16_t session, const proto::Nonce& master) noexcept {
        bus_ = bus;
        session_ = session;
        master_ = master;
        group_ = proto::derive_group_key(bus, session, master);
        n_ = 0;
        started_ = true;
    }
    bool started() const noexcept { return started_; }
    const proto::Nonce& master_nonce() const noexcept { return master_; }
    const proto::AuthKey& group() const noexcept { return group_; }

    // `station` accepted CONFIGURE with `module_nonce`, its report carrying `sequence`.
    void learn(const drv::Address& station, const proto::Nonce& module_nonce, std::uint32_t sequence) noexcept {
        StationKey* e = find(station);
        if (e == nullptr) {
            e = &entries_[n_ < entries_.size() ? n_++ : (next_overwrite_++ % entries_.size())];
            e->station = station;
        }
        e->key = proto::derive_module_key(bus_, session_, master_, module_nonce);
        e->sequence = sequence;
    }
    StationKey* find(const drv::Address& station) noexcept {
        for (std::size_t i = 0; i < n_; ++i)
            if (entries_[i].station == station) return &entries_[i];
        return nullptr;
    }

    // The master's management sequence: every CONFIGURE and STATE_COMMAND carries the next one.
    std::uint32_t next_sequence() noexcept { return ++sequence_; }

private:
    proto::AuthKey bus_{}, group_{};
    std::uint16_t session_ = 0;
    proto::Nonce master_{};
    bool started_ = false;
    std::array<StationKey, 2 * kMaxModules> entries_{};
    std::size_t n_ = 0, next_overwrite_ = 0;
    std::uint32_t sequence_ = 0;
};

}  // namespace vdc::master
