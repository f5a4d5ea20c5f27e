// ModuleNode: the I/O-free core of vdc-moduled (SOEM/Lely/IgH style). It takes one received
// vdc message (the bytes after the Ethernet header), the time in ns (passed in, never read
// from a clock) and the module's JointHardware, and writes zero or more reply messages into
// caller-provided buffers. The I/O edge (main.cpp) owns the socket, the clock and the threads.
//
// Per cycle (seed Section IV-A): A_REQUEST → read the joint, answer A_REPLY; B → Step 4
// (vdc::required_net_force), answer C_REPLY; D → Step 8 (vdc::joint_control_torque), clamp
// to the descriptor's torque limit, JointHardware::command_torque. In torque mode D is read
// as the joint torque (proto::decode_d_joint_torque_for) and applied after the same clamp.
// Each received frame's CRC is computed once (decode_message in handle()). Safety: watchdog (no
// valid D within N periods → torque off, brake, fault, STATUS_REPORT), position/velocity
// limits, no torque before enabled, black-channel checks (session, cycle, CRC).
// After construction no member function allocates (tests/module_daemon proves the cycle).
#pragma once
#include <algorithm>
#include <array>
#include <optional>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <span>

#include "vdcbus/core/control_gains.hpp"
#include "vdcbus/core/module_descriptor.hpp"
#include "vdcbus/core/module_law.hpp"
#include "vdcbus/core/signal_recreation.hpp"
#include "vdcbus/drivers/joint_hardware.hpp"
#include "vdcbus/module_daemon/state_machine.hpp"
#include "vdcbus/module_daemon/transition_log.hpp"
#include "vdcbus/protocol/auth.hpp"
#include "vdcbus/protocol/config.hpp"
#include "vdcbus/protocol/management.hpp"
#include "vdcbus/rt/spsc_ring.hpp"

namespace vdc::moduled {

// STATUS_REPORT fault bits this daemon adds in the range 8-31 of docs/protocol.md §5.5; defined
// with the wire format (protocol/management.hpp) so that the master and vdc-dump can name them.
namespace fault {
inline constexpr std::uint32_t position_limit = proto::fault::position_limit;
inline constexpr std::uint32_t velocity_limit = proto::fault::velocity_limit;
inline constexpr std::uint32_t joint_link = proto::fault::joint_link;
inline constexpr std::uint32_t non_finite = proto::fault::non_finite;
}  // namespace fault

enum class ControllerMode : std::uint8_t {
    vdc,     // Steps 4 and 8 (the seed's law)
    torque,  // baselines ctc/pid: D carries the joint torque (proto::JointTorqueCommand); B is ignored, no C reply
};

// Who the module is (DISCOVERY_REPLY) and what it sends in a descriptor read.
struct NodeIdentity {
    std::array<char, 32> name{};
    std::array<char, 16> serial{};
    std::uint16_t firmware_major = 0, firmware_minor = 1, firmware_patch = 0;
    std::span<const std::uint8_t> descriptor_text{};  // module_to_yaml(descriptor); must outlive the node
    std::array<std::uint8_t, 32> descriptor_hash{};    // BLAKE2b-256 of descriptor_text
};

struct NodeOptions {
    ControllerMode controller = ControllerMode::vdc;
    // No valid D for this many periods → fault. 50 (50 ms at 1 kHz, half the 100 ms an
    // EtherCAT sync manager watchdog defaults to): on the development VMs a SCHED_FIFO thread
    // is stalled ≥ 3 ms about 20 times and up to 10-24 ms once in 30 s (cyclictest), so 3
    // periods stopped every 30 s run there (docs/results.md).
    unsigned watchdog_periods = 50;
    std::uint8_t profiles = proto::kProfileCompact16Bit | proto::kProfileFull32Bit;
    // A D whose cycle's B was lost is applied with the last B's Step 4 for at most this many
    // cycles in a row (0: never; docs/module-daemon.md "Lost frames"). 3 at 1 kHz: the held
    // required velocity is then at most 3 ms old.
    unsigned held_b_periods = 3;
    double recreation_cutoff_hz = 100.0;  // low-pass of q̇ and d/dt V_r re-creation (lowered to rate/4)
    // The address the bus fixes (0: none, the master assigns it). On CAN a module's node id is
    // its address from power-on: its identifiers carry it before any CONFIGURE, so a CONFIGURE
    // naming another address is rejected (docs/protocol.md §6.2).
    std::uint8_t fixed_address = 0;
    // Keyed tags (docs/security.md): with the bus key every received frame must carry a valid
    // tag of its sender before anything of it is used, and every reply is tagged with
    // `identity` (this node's MAC, or its CAN station byte: the edge fills it in). Each accepted
    // CONFIGURE starts session keys from the master's nonce and a fresh one of the node's, made
    // from `nonce_seed` (random, drawn by the edge at start-up: docs/protocol.md §3.7).
    std::optional<proto::AuthKey> auth;
    std::array<std::uint8_t, 6> identity{};
    std::size_t identity_size = 0;
    proto::Nonce nonce_seed{};
    // Optional, shared by the nodes one thread steps (vdc-moduled --module 1-N): group frames'
    // tags are then computed once per frame, not once per node (proto::TagMemo).
    proto::TagMemo* group_tag_memo = nullptr;
};

// Every reason a frame was used or dropped, since start-up.
struct NodeCounters {
    std::uint64_t frames = 0;             // messages handed to handle()
    std::uint64_t decode_errors = 0;      // any decode failure except CRC and not_addressed
    std::uint64_t crc_errors = 0;
    std::uint64_t wrong_session = 0;      // session id not the configured one (ignored)
    std::uint64_t stale_cycle = 0;        // B/D whose cycle is not the current A cycle, or a repeat
    std::uint64_t not_addressed = 0;      // frames for other modules (normal on a shared bus)
    std::uint64_t ignored_in_state = 0;   // cyclic frames while not configured/enabled
    std::uint64_t a_requests = 0, a_replies = 0;
    std::uint64_t b_received = 0, c_replies = 0, b_ignored_torque_mode = 0;
    std::uint64_t d_received = 0, d_without_b = 0, torque_commands = 0;
    std::uint64_t d_with_held_b = 0;     // D applied with the last B's Step 4 (this cycle's B lost)
    std::uint64_t a_request_missed = 0;  // a B or D opened its period: the A request was lost
    std::uint64_t d_too_old = 0;         // D that waited longer than a period and was overtaken by a newer cycle's frames (not applied)
    std::uint64_t d_late_applied = 0;    // D that waited longer than a period with nothing queued behind it (applied)
    std::uint64_t torque_clamped = 0;     // D result beyond ±limits.torque
    std::uint64_t encoder_saturated = 0;  // values the protocol encoder clamped in our replies
    std::uint64_t watchdog_trips = 0, limit_trips = 0, hardware_faults = 0;
    std::uint64_t hardware_refusals = 0;  // command_torque/enable returned false
    std::uint64_t joint_read_failures = 0;
    std::uint64_t missed_command_reports = 0;  // the drive applied zero once (late command)
    std::uint64_t management_rejected = 0;
    // The black channel's rules (docs/module-daemon.md "Freshness and ownership"), by reason:
    std::uint64_t foreign_source = 0;           // a command (A, B, D, state) not from the owning master's station
    std::uint64_t configure_refused_owned = 0;  // CONFIGURE from another station while a session owns the node
    std::uint64_t cycle_not_newer = 0;          // an A request whose cycle is not after the last (replay, repeat)
    std::uint64_t cycle_beyond_window = 0;      // an A request too far ahead (more than the watchdog's periods)
    // With a key (NodeOptions::auth), frames refused before anything of them was used:
    std::uint64_t auth_no_tag = 0;     // no tag
    std::uint64_t auth_wrong_key = 0;  // tagged with another key id, or a tag that is not 16 bytes
    std::uint64_t auth_bad_tag = 0;    // a tag that does not match (forged, altered, another sender's, an earlier session's)
    std::uint64_t auth_no_session = 0;   // a session-keyed frame while the node has no session keys
    std::uint64_t auth_unconfirmed = 0;  // a B, D or group command before the master confirmed the session (its ENABLE)
    std::uint64_t auth_bus_keyed_command = 0;  // a state command under the bus key inside a session (only a takeover RESET may be)
    std::uint64_t management_not_newer = 0;    // an authenticated state command whose sequence is not after the last (replay, repeat)
    std::uint64_t tagged_without_key = 0;      // keyed tags on frames to a node without the key (used unchecked)
    std::uint64_t replies_dropped = 0;    // more replies than the caller gave buffers for
};

// A snapshot of everything diagnostics report (trivially copyable: it crosses an SpscRing).
struct NodeDiagnostics {
    State state = State::boot;
    std::uint32_t fault_bits = 0;
    std::uint8_t address = 0;
    std::uint16_t session = 0;
    std::uint32_t cycle = 0;
    proto::Profile profile = proto::Profile::compact16;
    std::uint32_t rate_hz = 0;
    double joint_position = 0.0, joint_velocity = 0.0, last_torque = 0.0;
    std::uint32_t joint_faults = 0;  // the joint's own fault bits (drv::fault::) behind the last joint fault
    std::array<double, 13> proximal_estimate{}, distal_estimate{};
    std::array<double, 4> joint_estimate{};
    NodeCounters counters;
};

// Largest message the node sends: DESCRIPTOR_READ_REPLY with a full chunk.
constexpr std::size_t kMaxReplyBytes = proto::message_length(10 + proto::kMaxDescriptorChunk, proto::kAuthTagBytes);
// Most replies one call can produce (e.g. watchdog report + A_REPLY + limit fault report).
constexpr std::size_t kMaxRepliesPerCall = 3;

struct ReplyFrame {
    std::array<std::uint8_t, kMaxReplyBytes> bytes{};
    std::size_t length = 0;
    // true: answers the frame just handled (send to its source); false: spontaneous (a
    // fault report): send to the master, i.e. the source of the accepted CONFIGURE.
    bool to_sender = true;
    // With a key: tagged with the bus key and the node's nonce (the reply to CONFIGURE, and
    // reports outside a session) instead of by its type's key (docs/protocol.md §3.7).
    bool bus_keyed = false;
};

// What the constructor does to the joint. make_safe: torque off, amplifier off, brake on (the
// power-on state). untouched: nothing, for a node built on a thread that does not own the joint
// (a spare built by the main thread while the real-time thread still drives the joint through
// the node it replaces); whoever swaps it in calls safe_stop() on the owning thread.
enum class JointAtStart : std::uint8_t { make_safe, untouched };

struct HandleResult {
    std::size_t replies = 0;            // buffers filled, in order
    bool accepted_configure = false;    // remember the frame's source as the master
};

class ModuleNode {
public:
    // `transitions` (optional) receives one record per state change or refused command.
    ModuleNode(const ModuleDescriptor& descriptor, const ControlGains& gains, const NodeIdentity& identity,
               const NodeOptions& options, drv::JointHardware& joint,
               rt::SpscRing<TransitionRecord>* transitions = nullptr,
               JointAtStart at_start = JointAtStart::make_safe);

    // One received message. `unicast`: it was sent to this module's own MAC (CONFIGURE and
    // DESCRIPTOR_READ are only accepted that way, so a group frame cannot reconfigure every
    // module at once). `from_master`: its source is the MAC of the master whose CONFIGURE this
    // node accepted (the edge remembers it); a RESET of another session is accepted only then,
    // unicast, in fault: a master restarted on the same interface takes over (docs/protocol.md).
    // `sender`: the frame's source as an authentication tag names it (its MAC, or its CAN
    // station byte); used only with NodeOptions::auth.
    // `received_ns`: when the frame arrived (the kernel's receive time on CLOCK_MONOTONIC; 0 =
    // unknown, taken as now_ns): a D that waited longer than a period is kept until
    // queue_drained() (applied) or a newer cycle's frame (dropped, `d_too_old`).
    HandleResult handle(std::span<const std::uint8_t> message, std::int64_t now_ns, bool unicast,
                        std::span<ReplyFrame> out, bool from_master = false,
                        std::span<const std::uint8_t> sender = {}, std::int64_t received_ns = 0) noexcept;

    // The edge has handled every frame that was queued: a late D kept by handle() is the newest
    // torque there is, and is applied now. Replies (a fault it raised) are spontaneous.
    std::size_t queue_drained(std::int64_t now_ns, std::span<ReplyFrame> out) noexcept;

    // Time-driven checks (watchdog, joint faults). Call whenever a receive deadline passes
    // and after each handled frame. Replies are spontaneous (to_sender = false).
    std::size_t tick(std::int64_t now_ns, std::span<ReplyFrame> out) noexcept;

    // When tick() must run next at the latest: the watchdog expiry or the joint driver's next
    // wish (a CAN drive's scheduled SYNC), whichever is first; INT64_MAX if neither.
    std::int64_t next_deadline_ns() const noexcept { return std::min(watchdog_deadline_ns_, joint_.next_poll_ns()); }

    // Torque off, brake on (shutdown of the daemon). The state is left as it is.
    void safe_stop() noexcept;

    State state() const noexcept { return sm_.state(); }
    const NodeIdentity& identity() const noexcept { return identity_; }
    std::uint32_t fault_bits() const noexcept { return fault_bits_; }
    std::uint8_t address() const noexcept { return address_; }
    std::uint16_t session() const noexcept { return session_; }
    std::int64_t period_ns() const noexcept { return period_ns_; }
    const NodeCounters& counters() const noexcept { return c_; }
    const ModuleData& data() const noexcept { return data_; }
    const proto::ProtocolConfig& protocol() const noexcept { return cfg_; }
    NodeDiagnostics diagnostics() const noexcept;

private:
    struct Out {
        std::span<ReplyFrame> frames;
        std::size_t n = 0;
        ReplyFrame* next(bool to_sender);
    };

    // Each takes the view handle() got from decode_message (its CRC already checked, once).
    void on_discovery(const proto::MessageView& msg, Out& out);
    // With a key: whether `m` carries its sender's valid tag (counted by reason otherwise), and
    // the tag on every reply the call produced.
    bool authentic(const proto::MessageView& m, std::span<const std::uint8_t> message,
                   std::span<const std::uint8_t> sender, std::int64_t now) noexcept;
    void tag_replies(Out& out) noexcept;
    void note_auth(AuthNotice what, std::uint64_t count, std::int64_t now) noexcept;
    void on_descriptor_read(const proto::MessageView& msg, bool unicast, Out& out);
    void on_diagnostics(const proto::MessageView& msg, bool unicast, Out& out);
    void on_configure(const proto::MessageView& msg, bool unicast, bool from_master,
                      std::span<const std::uint8_t> sender, std::int64_t now, HandleResult& r, Out& out);
    void on_state_command(const proto::MessageView& msg, bool unicast, std::int64_t now, Out& out);
    void on_a_request(const proto::MessageView& msg, std::int64_t now, Out& out);
    void on_b(const proto::MessageView& msg, std::int64_t now, Out& out);
    // The cycle counter's rules for an A request (counted when refused).
    bool fresh_cycle(std::uint32_t cycle);
    // Starts period `cycle`: reads the joint. false if it could not (fault raised if enabled).
    bool open_period(std::uint32_t cycle, std::int64_t now, Out& out);
    // For B and D: true if `cycle` is the open period, or a newer one within the window whose A
    // request was lost (then opened here); false, counted, otherwise.
    bool open_period_without_a(std::uint32_t cycle, std::int64_t now, Out& out);
    void check_limits(std::int64_t now, Out& out);
    void on_d(const proto::MessageView& msg, std::int64_t now, Out& out);
    void apply_d(double value, std::int64_t now, Out& out);
    void drop_late_d() noexcept;

    void check_watchdog(std::int64_t now, Out& out);
    void check_joint_faults(std::int64_t now, Out& out);
    void raise_fault(std::uint32_t bits, std::int64_t now, Out& out);
    void torque_off() noexcept;
    Transition apply(Event e, std::int64_t now, proto::ReportResult result);
    void log(const Transition& t, Event e, std::int64_t now, proto::ReportResult result);
    void status_report(proto::ReportReason reason, proto::ReportResult result, bool to_sender, Out& out);
    void count_decode_error(proto::Error e);
    bool cyclic_allowed();
    std::uint16_t header_status() const;
    std::uint8_t package_status() const;
    std::uint32_t saturation_count() const;

    ModuleDescriptor descriptor_;
    NodeIdentity identity_;
    NodeOptions options_;
    drv::JointHardware& joint_;
    rt::SpscRing<TransitionRecord>* transitions_;

    ModuleModel model_;
    ModuleData data_;
    FilteredDerivative velocity_filter_;  // q̇_k when the hardware gives only q_k

    StateMachine sm_;
    proto::ProtocolConfig cfg_;
    std::uint8_t address_ = proto::kUnconfigured;
    std::uint16_t session_ = 0;
    std::uint32_t rate_hz_ = 0;
    std::int64_t period_ns_ = 0;
    double dt_ = 0.0;
    std::uint32_t fault_bits_ = 0;
    std::int64_t watchdog_deadline_ns_ = std::numeric_limits<std::int64_t>::max();

    // Ownership: the session of the accepted CONFIGURE owns the node until its watchdog trips
    // or its master STOPs or RESETs it; only then may another station CONFIGURE.
    bool owned_ = false;
    std::array<std::uint8_t, 6> owner_{};  // the owning master's station bytes (DIAGNOSTICS_REPLY)
    // Freshness: the last accepted A cycle of this configuration (none yet: any cycle starts it).
    bool cycle_known_ = false;
    // Session keys (with NodeOptions::auth): derived at each accepted CONFIGURE from the
    // master's nonce and a fresh one of ours. Group-keyed frames other than A requests count only
    // once the master has shown it knows our nonce (a STATE_COMMAND under our module key: its
    // ENABLE), so a replayed earlier session cannot be started again. State commands carry the master's management
    // sequence in `cycle`; it must move forward. Our own reports carry ours.
    bool session_keys_ = false;
    bool confirmed_ = false;
    proto::AuthKey group_key_{}, module_key_{};
    proto::Nonce nonce_{};
    std::uint64_t nonces_drawn_ = 0;
    std::uint32_t master_sequence_ = 0, sequence_ = 0;
    // Cycle tracking: the A cycle opens a period; B and D must carry it (once each).
    bool have_cycle_ = false;
    std::uint32_t cycle_ = 0;
    bool b_done_ = false, d_done_ = false;
    bool step4_valid_ = false;      // a Step 4 ran since ENABLE (a held B may be used)
    unsigned held_b_run_ = 0;       // consecutive D applied with a held B
    std::int64_t received_ns_ = 0;  // arrival of the frame being handled
    // A D that waited longer than a period, until the queue behind it is known to be empty.
    struct LateD {
        bool pending = false;
        std::uint32_t cycle = 0;
        std::uint16_t session = 0;
        double value = 0.0;  // D_k, or τ_k in torque mode
    };
    LateD late_d_;
    std::uint32_t last_sent_cycle_ = 0;  // header cycle of spontaneous reports
    double q_ = 0.0, qd_ = 0.0, last_torque_ = 0.0;
    drv::FaultBits joint_faults_ = drv::fault::none;  // what the joint reported at the last joint fault
    bool brake_released_ = false;  // since ENABLE, with the first torque command

    NodeCounters c_{};
};

}  // namespace vdc::moduled
