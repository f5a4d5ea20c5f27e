// The rogue's attacks by name, which of them a run makes, and what it sent for each (pure).
#pragma once
#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

namespace vdc::rogue {

enum class Attack : std::uint8_t {
    garbage,            // random bytes with the protocol's EtherType (to the group and to the master)
    bad_crc,            // a well-formed D whose CRC does not match (to the group and to the master)
    spoof_d,            // D with the master's MAC, session and current cycle, a huge torque, no tag
    spoof_d_wrong_key,  // the same, tagged with a key that is not the bus's
    replay_d,           // a D of this run recorded earlier, sent again verbatim
    forge_a,            // an A reply for one module with its MAC, the current cycle, a wrong position, no tag
    forge_a_wrong_key,  // the same, tagged with a key that is not the bus's
    previous_session,   // the master's frames of an earlier run (--replay), sent as the current master's
    // Floods, --flood-rate frames a second each, from a thread of their own (not timed off the
    // master's frames, and not in "all": they are about load, the attacks above about forgery).
    flood_garbage,  // random bytes with the protocol's EtherType, to the group and to the master
    flood_foreign,  // well-formed frames with a right CRC that are not this run's (a second master's)
};
// The attacks "all" makes: the shots timed off the master's cycle.
constexpr std::size_t kAttackCount = 8;
constexpr std::size_t kFloodCount = 2;
constexpr std::size_t kAttackKinds = kAttackCount + kFloodCount;
constexpr std::array<std::string_view, kAttackKinds> kAttackNames{
    "garbage", "bad_crc", "spoof_d", "spoof_d_wrong_key", "replay_d", "forge_a", "forge_a_wrong_key",
    "previous_session", "flood_garbage", "flood_foreign"};
constexpr bool is_flood(Attack a) noexcept { return a == Attack::flood_garbage || a == Attack::flood_foreign; }

// flood_foreign's frames, in the order it sends them round: what a second master on the same
// wire (or one that copies this master) would put there.
enum class ForeignKind : std::uint8_t {
    a_request_copy,     // the master's latest A request, verbatim (its MAC, its tag): a repeated cycle
    b_other_session,    // a B with the master's MAC and cycle, another session id
    d_other_session,    // a D with the master's MAC and cycle, another session id, --torque
    a_request_foreign,  // an A request of the session, the next cycle, from the rogue's own MAC
    b_foreign,          // a B of the session and cycle from the rogue's own MAC
    d_foreign,          // a D of the session and cycle from the rogue's own MAC, --torque
};
constexpr std::size_t kForeignKinds = 6;
constexpr std::array<std::string_view, kForeignKinds> kForeignKindNames{
    "a_request_copy", "b_other_session", "d_other_session", "a_request_foreign", "b_foreign", "d_foreign"};

std::string_view to_string(Attack a) noexcept;
std::optional<Attack> parse_attack(std::string_view name) noexcept;

// A comma-separated list of attack names, "all" (every attack but the floods; previous_session
// only when a replay file is given) or "none" (listen and record only). Throws std::invalid_argument naming
// the word that is not an attack.
std::vector<Attack> parse_attack_list(const std::string& list, bool have_replay_file);

// What one attack sent.
struct AttackCounts {
    std::uint64_t sent = 0;         // frames put on the wire
    std::uint64_t to_group = 0;     // of them to the group MAC (every module receives them)
    std::uint64_t to_master = 0;    // of them to the master's MAC
    std::uint64_t send_errors = 0;  // sends the socket refused (not counted in sent)
    std::uint64_t skipped = 0;      // shots that had nothing to send (no module MAC, nothing recorded yet)
    // spoof_d*: whether the master's own D of the same cycle was seen after ours (ours first: a
    // module without the tag check takes ours and refuses the master's as a repeat) or before.
    std::uint64_t ahead_of_master = 0, behind_master = 0;
    std::array<std::uint64_t, 3> by_type{};  // previous_session: A_REQUEST, B, D frames sent
    // Floods: the target, the batches, how long the flood ran (first send to the last one's end).
    double flood_rate_fps = 0.0;
    std::uint64_t batches = 0;
    std::uint64_t behind_batches = 0;  // batches due while the previous one was still going out
    double active_s = 0.0;
    std::array<std::uint64_t, kForeignKinds> by_kind{};  // flood_foreign: frames sent per ForeignKind
    double achieved_fps() const noexcept { return active_s > 0.0 ? static_cast<double>(sent) / active_s : 0.0; }
};

struct AttackReport {
    std::array<AttackCounts, kAttackKinds> counts{};
    AttackCounts& operator[](Attack a) { return counts[static_cast<std::size_t>(a)]; }
    const AttackCounts& operator[](Attack a) const { return counts[static_cast<std::size_t>(a)]; }
    // {name: {sent, to_group, to_master, send_errors, skipped, ...}} for the attacks in `run`; a
    // flood adds flood_rate_fps, batches, behind_batches, active_s, achieved_fps (and by_kind).
    nlohmann::ordered_json to_json(const std::vector<Attack>& run) const;
};

}  // namespace vdc::rogue
