// MasterNode: the I/O-free core of vdc-master, symmetric with the modules' ModuleNode. It is
// handed each received message with its source and the time, and the time whenever the
// deadline it asked for passes; it returns the frames to send and the next deadline. It
// never sleeps, reads no clock, opens no socket and starts no thread: vdc-master's loop
// (master_run.cpp) is the edge that does those, and the tests step it in virtual time.
//
// The master's own phase:  discovering → describing → configuring → ready → enabling →
//                          running → stopping → done   (failed: start-up could not finish)
//                          running ⇄ held → resuming → running   (recovery, --on-loss hold)
// and one small state machine per module (module_slot.hpp), stepped as its frames arrive
// and every cycle. Start-up (discovery, descriptor read, assembly, configure, enable) is a
// sequence of these states with per-module transactions, never a blocking wait.
//
// Start-up and shutdown may allocate (descriptors, messages). From enable() on the node runs
// on the edge's real-time thread and allocates nothing, running or held: messages and events
// are fixed-size texts in storage made at construction (a message ring, an event vector with
// a cap), descriptors are read into buffers reserved at assembly. The one exception is the
// admission of a module offered for a vacant position (its descriptor parsed, compared with
// the lost one's, a baseline controller rebuilt): it allocates, once per offer, and counts what
// it allocated in management_allocations() so the edge can keep rt_allocations exact.
#pragma once
#include <cstdint>
#include <limits>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <fmt/format.h>

#include "vdcbus/master/master.hpp"
#include "vdcbus/master/descriptor_compare.hpp"
#include "vdcbus/master/module_slot.hpp"
#include "vdcbus/master/recovery_event.hpp"
#include "vdcbus/master/session_keys.hpp"
#include "vdcbus/master/tx_queue.hpp"
#include "vdcbus/protocol/management.hpp"

namespace vdc::master {

// One line the node has to say (docs/master.md's messages), cut and marked at the size.
using MasterMessage = FixedText<kReasonBytes>;
constexpr std::size_t kMaxMessages = 256;  // a burst of a hold with 64 modules vacated fits
constexpr std::size_t kMaxEvents = 1024;   // a run that holds more often than this is broken anyway
constexpr std::size_t kMaxRefused = 256;

enum class MasterPhase : std::uint8_t {
    discovering,  // DISCOVERY broadcast, replies collected for a window, retried
    describing,   // every module's descriptor read in chunks (all modules at once)
    configuring,  // assembled; CONFIGURE to every module
    ready,        // all configured: the edge may now go real-time, then call enable()
    enabling,     // ENABLE to all, every acceptance awaited
    running,      // the control cycle
    held,         // a module lost or faulted: all stopped, A only, vacant positions rediscovered
    resuming,     // every position filled: ENABLE to all, acceptances awaited (A goes on)
    stopping,     // DISABLE (planned end) or STOP (failure) to all, acceptances awaited
    done,         // the run is over (outcome() says why)
    failed,       // start-up could not finish (error(), exit_code())
};
const char* to_string(MasterPhase p);

// What one call asks of the edge: send these frames (in order), call tick() at this time.
struct NodeStep {
    std::span<const TxFrame> send;
    std::int64_t next_deadline_ns = std::numeric_limits<std::int64_t>::max();
};

class MasterNode {
public:
    // Checks the options (throws MasterError(2) naming the option). max_message_bytes: the
    // largest message the transport carries (drv::Transport::max_payload()); B, D and
    // descriptor chunks are sized by it.
    MasterNode(const MasterOptions& o, const drv::Address& group, std::size_t max_message_bytes);
    ~MasterNode();

    // Begin start-up (the first DISCOVERY broadcast).
    NodeStep start(std::int64_t now_ns);
    // One received message (the bytes after the transport's header) from `source`. Only what
    // the frame itself completes happens here (e.g. the last A reply closes A); expired
    // deadlines are tick()'s, so the edge hands over every queued frame first.
    NodeStep handle(std::span<const std::uint8_t> message, const drv::Address& source, std::int64_t now_ns);
    // The deadline passed (or the edge woke for another reason): time-driven steps.
    NodeStep tick(std::int64_t now_ns);
    // From ready: ENABLE every module; running follows once all accepted.
    NodeStep enable(std::int64_t now_ns);
    // Stop at the next cycle boundary (SIGINT/SIGTERM): the run ends as interrupted.
    void request_stop(int signal) noexcept;
    // The operator asks a held arm to resume (vdc-master: SIGUSR1). Acted on when every
    // position is filled; a request while one is vacant is refused with a message.
    NodeStep request_resume(std::int64_t now_ns);
    // The edge could not send `frame`: counted; during start-up it fails the start-up.
    void send_failed(const TxFrame& frame, drv::Status status);

    MasterPhase phase() const noexcept { return phase_; }
    // The control cycle runs (running, held, resuming): the edge sleeps between cycles.
    bool cycling() const noexcept {
        return phase_ == MasterPhase::running || phase_ == MasterPhase::held || phase_ == MasterPhase::resuming;
    }
    std::int64_t next_deadline_ns() const noexcept;
    // failed: what went wrong and the exit code (1 runtime, 2 configuration).
    const std::string& error() const noexcept { return error_; }
    int exit_code() const noexcept { return exit_code_; }
    // The node's messages for the edge to print, oldest first. pop_message takes one (no
    // allocation: the edge's printing thread drains the ring while the RT thread pushes);
    // take_messages takes all as strings (allocates: for a single-threaded caller).
    bool pop_message(MasterMessage& m) noexcept { return messages_.pop(m); }
    std::vector<std::string> take_messages();
    // Messages lost because the ring was full (the printer fell behind).
    std::uint64_t messages_dropped() const noexcept { return messages_.dropped(); }
    // Heap allocations the spare admission made (see above); the edge subtracts them from its
    // real-time thread's count.
    std::uint64_t management_allocations() const noexcept { return management_allocations_; }

    const std::vector<ModuleSlot>& slots() const noexcept { return slots_; }
    // The assembled chain (valid from configuring on).
    MasterRuntime& runtime() noexcept { return *rt_; }
    const MasterRuntime& runtime() const noexcept { return *rt_; }
    bool has_runtime() const noexcept { return rt_ != nullptr; }
    // Why the run ended (stop = none: the planned number of cycles ran).
    const CycleOutcome& outcome() const noexcept { return outcome_; }
    // "module m3 (address 3) lost: no A reply for 4 cycles"
    std::string describe(const CycleOutcome& o) const { return std::string(describe_text(o).view()); }
    MasterMessage describe_text(const CycleOutcome& o) const noexcept;
    // Modules that did not accept the final DISABLE/STOP ("m2 (no answer)").
    std::vector<std::string> unacknowledged() const;
    const MasterCounters& counters() const noexcept;
    // Holds, replacements and resumes, in order (the JSON summary's "events").
    // At most kMaxEvents (reserved at construction); beyond, they are counted here.
    const std::vector<RecoveryEvent>& events() const noexcept { return events_; }
    std::uint64_t events_dropped() const noexcept { return events_dropped_; }
    // The run ended while the arm was held (what held it: outcome()).
    bool ended_held() const noexcept { return ended_held_; }
    // Where each cycle's record goes (the logger's ring); set before enable().
    void set_cycle_ring(rt::SpscRing<CycleRecord>* ring) noexcept { ring_ = ring; }

private:
    // A message to print: formatted into a fixed-size text and pushed to the ring.
    template <class... A>
    void say(fmt::format_string<A...> f, A&&... args) noexcept {
        MasterMessage m;
        m.format(f, std::forward<A>(args)...);
        messages_.push(m);
    }
    void note(std::string_view text) noexcept { say("{}", text); }
    NodeStep step_result();
    // With a key: tag `f` with the key its type and destination call for (docs/protocol.md
    // §3.7), and check a received frame's tag the same way (counted by reason when refused).
    void tag(TxFrame& f) noexcept;
    bool authentic(const proto::MessageView& v, std::span<const std::uint8_t> message, const drv::Address& source,
                   MasterCounters& c) noexcept;
    // The sequence the next CONFIGURE or STATE_COMMAND carries in `cycle` (with a key), else `cycle`.
    std::uint32_t management_cycle(std::uint32_t cycle) noexcept { return o_.auth ? keys_.next_sequence() : cycle; }
    void advance(std::int64_t now_ns);
    void fail(int code, const std::string& what);
    void on_management(const proto::MessageView& v, const drv::Address& source, std::int64_t now_ns);
    void send_discovery(std::int64_t now_ns);
    void finish_discovery(std::int64_t now_ns);
    void request_chunk(ModuleSlot& s, ModuleInfo& who, std::int64_t now_ns);
    void finish_descriptor(ModuleSlot& s, std::int64_t now_ns);
    void assemble_chain(std::int64_t now_ns);
    void send_configure(ModuleSlot& s, const ModuleInfo& who, std::int64_t now_ns);
    void send_reset(ModuleSlot& s, const ModuleInfo& who, std::int64_t now_ns);
    void send_state_command(proto::StateCommandCode cmd, std::int64_t now_ns);
    void begin_stopping(const CycleOutcome& why, std::int64_t now_ns);
    // Recovery (master_recovery.cpp).
    void begin_hold(const CycleOutcome& why, std::int64_t now_ns);
    void vacate(std::size_t k, SlotState why, std::string_view reason, std::int64_t now_ns);
    void on_recovery(const proto::MessageView& v, const drv::Address& source, std::int64_t now_ns);
    void offer(const proto::Management<proto::DiscoveryReply>& m, const drv::Address& source, std::int64_t now_ns);
    void spare_described(ModuleSlot& s, std::int64_t now_ns);
    void spare_configured(ModuleSlot& s, std::int64_t now_ns);
    void refuse(ModuleSlot& s, std::string_view why, std::int64_t now_ns, const FieldDifference* field = nullptr);
    void advance_recovery(std::int64_t now_ns);
    void maybe_resume(std::int64_t now_ns);
    void finish_resume(std::int64_t now_ns);
    // The new event, or nullptr past kMaxEvents (counted in events_dropped_).
    RecoveryEvent* record(RecoveryKind kind, int module, std::string_view reason, std::int64_t now_ns) noexcept;
    std::int64_t recovery_deadline_ns() const noexcept;
    void end_exchange(bool a, std::int64_t now_ns);
    void after_cycle(const CycleOutcome& out, std::int64_t now_ns);
    void step_after_cycle(const CycleOutcome& out, std::int64_t now_ns);
    ModuleSlot* slot_of(const drv::Address& station);

    MasterOptions o_;
    drv::Address group_;
    std::size_t max_message_bytes_;
    std::size_t expected_ = 0;
    MasterPhase phase_ = MasterPhase::discovering;
    std::vector<ModuleSlot> slots_;
    std::unique_ptr<MasterRuntime> rt_;
    rt::SpscRing<CycleRecord>* ring_ = nullptr;
    TxQueue tx_;
    SessionKeys keys_;  // with a key (MasterOptions::auth)
    rt::SpscRing<MasterMessage> messages_{kMaxMessages};
    std::string error_;
    int exit_code_ = 0;
    CycleOutcome outcome_;
    MasterCounters startup_counters_;  // before the runtime exists
    int attempt_ = 0;
    std::int64_t phase_deadline_ns_ = std::numeric_limits<std::int64_t>::max();
    std::uint16_t descriptor_chunk_ = 0;
    proto::StateCommandCode command_ = proto::StateCommandCode::enable;
    int stop_signal_ = 0;
    // Recovery.
    CycleOutcome hold_reason_;  // what put the arm in the current (or last) hold
    bool resume_requested_ = false;
    bool ended_held_ = false;
    std::int64_t rediscover_ns_ = std::numeric_limits<std::int64_t>::max();
    std::vector<RecoveryEvent> events_;  // reserved: kMaxEvents
    std::uint64_t events_dropped_ = 0;
    struct RefusedOffer {
        drv::Address station;
        FixedText<kSerialBytes> serial;
    };
    std::vector<RefusedOffer> refused_;  // offers refused (reserved: kMaxRefused; beyond, read again)
    std::uint64_t management_allocations_ = 0;
};

}  // namespace vdc::master
