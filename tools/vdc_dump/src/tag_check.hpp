// Keyed tags over a capture (docs/protocol.md §3.6-3.7, docs/debugging.md "Tags"): with the bus
// key, follow the sessions as the stations do and judge every tagged message with the key its
// role calls for (proto::key_role). CONFIGURE (bus key) gives the master's nonce for its
// session; the module's acceptance (bus key) its own. From those: the group key per (master
// station, session) and the key of each module station, from its latest acceptance. Without a
// key the tag is only described (`unchecked`). Pure: frames in, verdicts out, no I/O.
#pragma once
#include <array>
#include <cstdint>
#include <map>
#include <optional>
#include <set>
#include <span>
#include <utility>

#include "frame.hpp"
#include "vdcbus/protocol/auth.hpp"

namespace vdc::dump {

// A station as a tag names it: its 6-byte MAC on Ethernet, one station byte on CAN (the node
// id, or 0x80 for the master: drv::station_bytes).
struct Station {
    std::array<std::uint8_t, 6> bytes{};
    std::uint8_t size = 0;
    std::span<const std::uint8_t> span() const { return {bytes.data(), size}; }
    auto operator<=>(const Station&) const = default;
};
constexpr std::uint8_t kCanMasterStation = 0x80;  // drv::kCanMasterStation

// Who sent a frame, and who it is for when it goes to one station (Ethernet: a unicast
// destination MAC; CAN: the node of a master function's identifier).
Station sender_of(const DecodedFrame& f);
std::optional<Station> receiver_of(const DecodedFrame& f);

struct TagCounts {
    std::uint64_t tagged = 0, ok = 0, bad = 0, no_key = 0, untagged = 0, unchecked = 0;
};

class TagChecker {
public:
    TagChecker() = default;  // no key: every tagged frame is `unchecked`
    explicit TagChecker(const proto::AuthKey& bus) : bus_(bus) {}
    bool has_key() const { return bus_.has_value(); }
    // Describe and judge f's tag (f.tag), and learn the session keys it brings. Frames whose
    // CRC failed are left alone. Call in capture order.
    void check(DecodedFrame& f);
    const TagCounts& counts() const { return counts_; }

private:
    struct GroupKey {
        proto::Nonce master_nonce{};
        proto::AuthKey key{};
    };
    struct Pending {  // a CONFIGURE that checked, waiting for the module's acceptance
        proto::Nonce master_nonce{};
        std::uint8_t address = 0;
    };
    struct ModuleKey {
        std::uint16_t session = 0;
        std::uint8_t address = 0;
        proto::AuthKey key{};
    };
    // The key a session-keyed frame needs: found, or why not.
    struct Choice {
        const proto::AuthKey* key = nullptr;
        TagVerdict missing = TagVerdict::no_key;  // when key is null: no_key or bad
        std::string why;
    };
    Choice group_key(const Station& sender, std::uint16_t session) const;
    Choice module_key(const Station& module, std::uint16_t session, std::uint8_t address) const;
    void learn(const DecodedFrame& f, const proto::MessageView& v, const Station& sender, bool checked);

    std::optional<proto::AuthKey> bus_;
    TagCounts counts_;
    std::map<std::pair<Station, std::uint16_t>, GroupKey> groups_;    // (master, session)
    std::map<Station, std::uint16_t> current_;                        // master -> its latest session
    std::map<std::pair<Station, std::uint16_t>, Pending> pending_;    // (module, session)
    std::map<Station, ModuleKey> modules_;                            // module -> key of its latest acceptance
    std::set<std::uint16_t> configured_;                              // sessions a captured CONFIGURE opened
    std::set<std::uint16_t> configure_failed_;                        // ... whose CONFIGURE did not check
    std::set<Station> acceptance_failed_;                             // modules whose acceptance did not check
};

}  // namespace vdc::dump
