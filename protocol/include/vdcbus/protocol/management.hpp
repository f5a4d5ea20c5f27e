// Management messages: discovery, descriptor read, configure, state commands, status/fault
// reports (docs/protocol.md §5). Pure; text fields are fixed-size byte arrays.
#pragma once
#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <span>

#include "vdcbus/protocol/config.hpp"
#include "vdcbus/protocol/error.hpp"
#include "vdcbus/protocol/message.hpp"

namespace vdc::proto {

enum class ModuleState : std::uint8_t { unconfigured = 0, configured = 1, enabled = 2, stopped = 3, fault = 4 };
enum class StateCommandCode : std::uint8_t { enable = 1, disable = 2, stop = 3, reset = 4 };
enum class ReportReason : std::uint8_t { configure_reply = 0, state_command_reply = 1, fault_raised = 2, fault_cleared = 3 };
enum class ReportResult : std::uint8_t { accepted = 0, rejected_invalid = 1, rejected_state = 2 };

// STATUS_REPORT fault bits.
namespace fault {
constexpr std::uint32_t over_temperature = 1u << 0;
constexpr std::uint32_t over_current = 1u << 1;
constexpr std::uint32_t encoder = 1u << 2;
constexpr std::uint32_t supply = 1u << 3;
constexpr std::uint32_t cycle_watchdog = 1u << 4;
constexpr std::uint32_t integrity = 1u << 5;
constexpr std::uint32_t saturation = 1u << 6;
constexpr std::uint32_t configuration = 1u << 7;
// Bits vdc-moduled adds in the range 8-31 that docs/protocol.md §5.5 leaves to the module (a
// receiver that does not know them still sees a non-zero fault word).
constexpr std::uint32_t position_limit = 1u << 8;  // q_k outside limits.position
constexpr std::uint32_t velocity_limit = 1u << 9;  // |q̇_k| > limits.velocity
constexpr std::uint32_t joint_link = 1u << 10;     // joint hardware unreachable / refused / internal
constexpr std::uint32_t non_finite = 1u << 11;     // Step 4/8 produced NaN or ∞ (no torque applied)
}  // namespace fault

// "cycle_watchdog|encoder", "none" for 0; bits without a name as "bit12" etc.
std::string fault_text(std::uint32_t bits);

constexpr std::uint8_t kProfileCompact16Bit = 0x01;
constexpr std::uint8_t kProfileFull32Bit = 0x02;
constexpr std::size_t kMaxDescriptorChunk = 1024;
constexpr std::uint32_t kMaxCycleRateHz = 100000;

struct DiscoveryReply {
    std::array<char, 32> name{};    // UTF-8, NUL-padded
    std::array<char, 16> serial{};  // ASCII, NUL-padded
    std::uint16_t firmware_major = 0, firmware_minor = 0, firmware_patch = 0;
    std::uint32_t descriptor_length = 0;
    std::array<std::uint8_t, 32> descriptor_hash{};  // BLAKE2b-256 of the descriptor text (input)
    std::uint8_t profiles = kProfileCompact16Bit;
    ModuleState state = ModuleState::unconfigured;
};
struct DescriptorReadRequest {
    std::uint32_t offset = 0;
    std::uint16_t length = 0;  // 1 … kMaxDescriptorChunk
};
struct DescriptorReadReply {
    std::uint32_t offset = 0;
    std::uint32_t total_length = 0;
    std::span<const std::uint8_t> chunk{};  // views the input (decode) / the caller's text (encode)
};
struct Configure {
    std::uint8_t address = 1;  // 1 … 254
    Profile profile = Profile::compact16;
    std::uint16_t session = 1;  // ≠ 0
    std::uint32_t cycle_rate_hz = 1000;
    WireScales scales;
};
struct StatusReport {
    ModuleState state = ModuleState::unconfigured;
    ReportReason reason = ReportReason::fault_raised;
    ReportResult result = ReportResult::accepted;
    std::uint32_t fault_bits = 0;
    std::uint32_t saturation_count = 0;
};

// DIAGNOSTICS_REPLY (docs/protocol.md §5.6): what an operator tool reads of a module without
// changing anything: its state, faults, owner and counters. Counters saturate at 2^32 − 1.
namespace diag {
enum Counter : std::size_t {
    frames,            // messages received
    crc_errors,        // CRC-32C failed
    decode_errors,     // any other decode failure
    wrong_session,     // session id not the configured one
    stale_cycle,       // B/D not of the current cycle, repeats, A requests not newer or too far ahead
    foreign_source,    // commands from a station that does not own the session, CONFIGURE refused
    auth_refused,      // frames refused by the tag check, every reason
    a_replies,         // cycles answered
    torques_applied,   // D frames that commanded the joint
    held_b,            // D applied with the last B's Step 4 (this cycle's B lost)
    d_too_old,         // D frames dropped for age
    watchdog_trips,    // no valid D within the watchdog's periods
    limit_trips,       // position or velocity limit
    hardware_faults,   // the joint reported a fault or refused a command
    count
};
}  // namespace diag
// The counters' names, in wire order ("frames", "crc_errors", ...).
const char* diagnostic_counter_name(std::size_t i) noexcept;
constexpr std::uint8_t kDiagOwned = 0x01;      // a session is configured (`session`, `owner` are its)
constexpr std::uint8_t kDiagConfirmed = 0x02;  // with keyed tags: the session's master confirmed it

struct DiagnosticsReply {
    ModuleState state = ModuleState::unconfigured;
    std::uint8_t flags = 0;    // kDiagOwned | kDiagConfirmed
    std::uint16_t session = 0;  // 0: none
    std::uint32_t fault_bits = 0;
    std::uint32_t saturation_count = 0;
    // The owning master's station: its MAC on Ethernet; on CAN one station byte then zeros.
    std::array<std::uint8_t, 6> owner{};
    std::uint16_t watchdog_periods = 0;
    std::array<std::uint32_t, diag::count> counters{};
};

// A management message decoded with its header (address, cycle, session, status).
template <class T>
struct Management {
    Header header;
    T body;
};
struct Empty {};

// Every decoder has a MessageView form (what decode_message returned; the CRC is not computed
// again) and a byte-span form (decode_message, then the view form): docs/protocol.md §9a.
// Header `address`: destination for master → module, the sender's for module → master.
// `profile` is the sender's current profile (carried, not used by the payload).
Encoded encode_discovery_request(std::span<std::uint8_t> out, const MessageContext& ctx, Profile profile);
Decoded<Management<Empty>> decode_discovery_request(const MessageView& msg);
Decoded<Management<Empty>> decode_discovery_request(std::span<const std::uint8_t> msg);
Encoded encode_discovery_reply(std::span<std::uint8_t> out, const MessageContext& ctx, Profile profile,
                               std::uint8_t address, const DiscoveryReply& v);
Decoded<Management<DiscoveryReply>> decode_discovery_reply(const MessageView& msg);
Decoded<Management<DiscoveryReply>> decode_discovery_reply(std::span<const std::uint8_t> msg);
Encoded encode_descriptor_read_request(std::span<std::uint8_t> out, const MessageContext& ctx, Profile profile,
                                       std::uint8_t address, const DescriptorReadRequest& v);
Decoded<Management<DescriptorReadRequest>> decode_descriptor_read_request(const MessageView& msg);
Decoded<Management<DescriptorReadRequest>> decode_descriptor_read_request(std::span<const std::uint8_t> msg);
Encoded encode_descriptor_read_reply(std::span<std::uint8_t> out, const MessageContext& ctx, Profile profile,
                                     std::uint8_t address, const DescriptorReadReply& v);
Decoded<Management<DescriptorReadReply>> decode_descriptor_read_reply(const MessageView& msg);
Decoded<Management<DescriptorReadReply>> decode_descriptor_read_reply(std::span<const std::uint8_t> msg);
Encoded encode_configure(std::span<std::uint8_t> out, const MessageContext& ctx, Profile profile,
                         std::uint8_t address, const Configure& v);
Decoded<Management<Configure>> decode_configure(const MessageView& msg);
Decoded<Management<Configure>> decode_configure(std::span<const std::uint8_t> msg);
Encoded encode_state_command(std::span<std::uint8_t> out, const MessageContext& ctx, Profile profile,
                             std::uint8_t address, StateCommandCode v);
Decoded<Management<StateCommandCode>> decode_state_command(const MessageView& msg);
Decoded<Management<StateCommandCode>> decode_state_command(std::span<const std::uint8_t> msg);
Encoded encode_status_report(std::span<std::uint8_t> out, const MessageContext& ctx, Profile profile,
                             std::uint8_t address, const StatusReport& v);
Decoded<Management<StatusReport>> decode_status_report(const MessageView& msg);
Decoded<Management<StatusReport>> decode_status_report(std::span<const std::uint8_t> msg);
// DIAGNOSTICS_REQUEST: address = one module or kBroadcast, no payload; the header `cycle` is the
// requester's token, echoed by the reply.
Encoded encode_diagnostics_request(std::span<std::uint8_t> out, const MessageContext& ctx, Profile profile,
                                   std::uint8_t address);
Decoded<Management<Empty>> decode_diagnostics_request(const MessageView& msg);
Decoded<Management<Empty>> decode_diagnostics_request(std::span<const std::uint8_t> msg);
Encoded encode_diagnostics_reply(std::span<std::uint8_t> out, const MessageContext& ctx, Profile profile,
                                 std::uint8_t address, const DiagnosticsReply& v);
Decoded<Management<DiagnosticsReply>> decode_diagnostics_reply(const MessageView& msg);
Decoded<Management<DiagnosticsReply>> decode_diagnostics_reply(std::span<const std::uint8_t> msg);

// The wire names of the management enums, as the tools print them: "unconfigured" ... "fault";
// "enable" ... "reset"; "configure_reply" ... "fault_cleared"; "accepted", "rejected_invalid",
// "rejected_state".
const char* to_string(ModuleState s) noexcept;
const char* to_string(StateCommandCode c) noexcept;
const char* to_string(ReportReason r) noexcept;
const char* to_string(ReportResult r) noexcept;

// Copy a C string into a fixed NUL-padded field (truncating) and read one back as a view.
template <std::size_t N>
constexpr std::array<char, N> fixed_text(const char* s) {
    std::array<char, N> a{};
    for (std::size_t i = 0; i < N && s[i] != '\0'; ++i) a[i] = s[i];
    return a;
}
template <std::size_t N>
constexpr std::size_t fixed_text_length(const std::array<char, N>& a) {
    std::size_t n = 0;
    while (n < N && a[n] != '\0') ++n;
    return n;
}

}  // namespace vdc::proto
