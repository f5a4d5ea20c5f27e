// Layout of the shared-memory segment between vdc-sim-arm and the module daemons'
// SimulatedJoint clients (POSIX shm in /dev/shm: it works across network namespaces because
// the mount namespace is shared). Every shared field is a lock-free std::atomic, so a reader
// never blocks and a killed process can never leave a lock held.
//
// Who writes what:
//   header: the simulator only (after `magic` is published, the constant fields never change).
//   slot.state (position, velocity, state_cycle, applied_torque): the simulator, under the
//     per-slot seqlock `state_seq` (odd while writing), so a reader gets a consistent sample.
//   slot.command (torque, command_cycle, enabled, brake, ...): the one client of that slot.
//   slot.faults: the simulator sets bits (fetch_or), the client clears them (fetch_and).
//   header.step_seq: the simulator (+1 after every publish); header.step_waiters: the clients
//     blocked in wait_step (+1 before, −1 after). One futex word for the whole arm.
//   header.command_seq: every client (+1 after each command, enable and disable);
//     header.command_waiters: the simulator while it blocks in wait_command (lock-step).
#pragma once
#include <linux/futex.h>
#include <sched.h>
#include <sys/syscall.h>
#include <time.h>
#include <unistd.h>

#include <cerrno>
#include <climits>

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <type_traits>

namespace vdc::drv::sim {

inline constexpr std::uint64_t segment_magic = 0x5644434253494D31ull;  // "VDCBSIM1"
// 2: header.step_seq / step_waiters / step_wakes (one futex word for the arm) replace the
//    per-slot futex wake on state_seq; the header grew to two cache lines.
// 3: header.command_seq / command_waiters: the lock-step simulator blocks until a command
//    comes instead of polling every 20 us; the header grew to three cache lines.
inline constexpr std::uint32_t segment_version = 3;
inline constexpr std::uint32_t max_modules = 64;

enum class ClockMode : std::uint32_t {
    lockstep = 0,  // advance one period when every enabled module's torque for the cycle arrived
    realtime = 1,  // advance on an absolute CLOCK_MONOTONIC schedule with the latest torques
};

static_assert(std::atomic<double>::is_always_lock_free);
static_assert(std::atomic<std::uint64_t>::is_always_lock_free);
static_assert(std::atomic<std::int64_t>::is_always_lock_free);
static_assert(std::atomic<std::uint32_t>::is_always_lock_free);

struct alignas(64) ModuleSlot {
    // --- state, written by the simulator under state_seq (a seqlock only, not a futex word) ---
    std::atomic<std::uint32_t> state_seq{0};
    std::atomic<std::uint64_t> state_cycle{0};  // the cycle whose start this sample describes
    std::atomic<double> position{0.0};          // rad
    std::atomic<double> velocity{0.0};          // rad/s
    std::atomic<double> applied_torque{0.0};    // what the drive applied during the last cycle, N·m

    // --- command, written by the client ---
    std::atomic<double> torque{0.0};                     // commanded, N·m
    std::atomic<std::uint64_t> command_cycle{~0ull};     // state_cycle the torque answers
    std::atomic<std::uint64_t> command_count{0};
    std::atomic<std::int64_t> last_command_ns{0};        // CLOCK_MONOTONIC of the last command
    std::atomic<std::uint32_t> enabled{0};
    std::atomic<std::uint32_t> brake{1};                 // 1 = engaged (the power-on state)
    std::atomic<std::int64_t> disabled_ns{0};            // CLOCK_MONOTONIC of the last disable
    std::atomic<std::uint32_t> client_pid{0};            // 0 = no client attached
    // The drive's own watchdog (an EtherCAT SyncManager watchdog, a CiA 402 drive's timeout):
    // while enabled, no command for this long → torque off and brake on, latched as
    // fault::command_watchdog until the client disables. Enforced by the simulator, so a dead
    // or frozen client cannot hold a torque. 0 = the simulator's --command-timeout (no latch).
    std::atomic<std::int64_t> watchdog_ns{0};

    // --- set by the simulator, cleared by the client ---
    std::atomic<std::uint32_t> faults{0};

    // --- counters, written by the simulator ---
    std::atomic<std::uint64_t> missed_commands{0};  // cycles stepped without this slot's torque
    std::atomic<std::uint64_t> saturated{0};        // cycles the torque limit clipped the command
    std::atomic<std::uint64_t> watchdog_trips{0};   // times the drive's watchdog switched the torque off
};

struct alignas(64) SegmentHeader {
    // magic, version and sim_pid keep these offsets in every version of the layout, so open()
    // can name the version of a segment of any layout and create() the pid of any stale one.
    std::atomic<std::uint64_t> magic{0};  // published last by the simulator (release)
    std::uint32_t version = 0;
    std::uint32_t n_modules = 0;
    double period_s = 0.0;
    ClockMode clock = ClockMode::lockstep;
    std::uint32_t sim_pid = 0;
    std::atomic<std::uint64_t> cycle{0};     // the cycle the simulator now waits on / runs
    std::atomic<double> sim_time{0.0};       // s, = cycle * period_s
    std::atomic<std::uint32_t> running{0};   // 1 while the simulator steps; 0 after it stops
    // CLOCK_MONOTONIC ns, refreshed by the simulator every tick (real time) or every turn of
    // its wait (lock-step, at least every command_wait_slice_ns), so a client can tell a
    // crashed simulator, which leaves running = 1 behind, from a slow one.
    std::atomic<std::int64_t> heartbeat_ns{0};

    // --- "the arm stepped": one futex word for all slots, on its own cache line ---
    // step_seq: +1 after every publish (all slots' states written) and when the simulator
    // stops. step_waiters: clients now inside wait_step; the simulator calls FUTEX_WAKE only
    // when it is non-zero (see announce_step). step_wakes: FUTEX_WAKE calls it made.
    alignas(64) std::atomic<std::uint32_t> step_seq{0};
    std::atomic<std::uint32_t> step_waiters{0};
    std::atomic<std::uint64_t> step_wakes{0};

    // --- "a client commanded": the lock-step simulator's futex word, on its own cache line ---
    // command_seq: +1 after every command_cycle or enabled store of any slot.
    // command_waiters: 1 while the simulator is inside wait_command; a client calls FUTEX_WAKE
    // only then (announce_command), so a command costs no system call while the arm steps.
    alignas(64) std::atomic<std::uint32_t> command_seq{0};
    std::atomic<std::uint32_t> command_waiters{0};
};

// The longest single sleep of the lock-step simulator in wait_command: it refreshes its
// heartbeat and re-checks its stop flag that often when no command comes.
inline constexpr std::int64_t command_wait_slice_ns = 50'000'000;

// A heartbeat older than this (or than 3 periods, if longer) means the simulator is gone
// (generous: a loaded 2-core machine can deschedule a process for tens of milliseconds).
inline constexpr std::int64_t heartbeat_stale_ns = 1'000'000'000;

struct Segment {
    SegmentHeader header;
    ModuleSlot slots[max_modules];
};

// The segment is mapped in several processes; these make that safe.
static_assert(std::is_standard_layout_v<Segment>);
// The fields every version keeps in place (SharedSegment::open and create read them from a
// segment of any version).
static_assert(offsetof(SegmentHeader, magic) == 0 && offsetof(SegmentHeader, version) == 8 &&
              offsetof(SegmentHeader, sim_pid) == 28);
inline constexpr std::size_t segment_bytes = sizeof(Segment);

// Consistent read of a slot's state (seqlock reader: retries while the simulator writes).
struct StateSample {
    std::uint64_t cycle = 0;
    double position = 0.0;
    double velocity = 0.0;
    double applied_torque = 0.0;
};

// Bounded: a simulator killed in the middle of a write leaves the sequence odd forever, so
// the reader gives up (false) instead of spinning. A simulator merely preempted inside its
// ~20 ns write is waited out: 1000 spins, then up to 2000 sleeps of 10 us (20 ms or more). A
// sleep, not sched_yield(): a SCHED_FIFO reader above the simulator's priority (a drive
// simulator answering its SYNC) that preempted the write would yield only to its own
// priority, so the write could never finish while it spins (in UML that held a drive for
// ~100 ms: its heartbeat was judged lost and the arm hardly stepped).
inline bool read_state(const ModuleSlot& s, StateSample& out) noexcept {
    for (int i = 0; i < 3000; ++i) {
        if (i >= 1000) {
            const timespec ten_us{0, 10'000};
            ::nanosleep(&ten_us, nullptr);
        }
        const std::uint32_t before = s.state_seq.load(std::memory_order_acquire);
        if (before & 1u) continue;  // writer in progress
        StateSample v;
        v.cycle = s.state_cycle.load(std::memory_order_relaxed);
        v.position = s.position.load(std::memory_order_relaxed);
        v.velocity = s.velocity.load(std::memory_order_relaxed);
        v.applied_torque = s.applied_torque.load(std::memory_order_relaxed);
        std::atomic_thread_fence(std::memory_order_acquire);
        if (s.state_seq.load(std::memory_order_relaxed) == before) {
            out = v;
            return true;
        }
    }
    return false;
}

// Seqlock writer (the simulator only).
inline void write_state(ModuleSlot& s, const StateSample& v) noexcept {
    const std::uint32_t seq = s.state_seq.load(std::memory_order_relaxed);
    s.state_seq.store(seq + 1, std::memory_order_relaxed);
    std::atomic_thread_fence(std::memory_order_release);
    s.state_cycle.store(v.cycle, std::memory_order_relaxed);
    s.position.store(v.position, std::memory_order_relaxed);
    s.velocity.store(v.velocity, std::memory_order_relaxed);
    s.applied_torque.store(v.applied_torque, std::memory_order_relaxed);
    s.state_seq.store(seq + 2, std::memory_order_release);
}

// Blocking wait for the arm's next step, across processes (a shared, not private, futex on
// header.step_seq: every client of the arm, in any process, waits on this one word). A
// lock-step client must block rather than spin: a SCHED_FIFO spinner (even with sched_yield,
// which only yields to its own priority) keeps every lower class off the CPU (softirq
// threads that deliver the bus frames, the kernel's fair server), and the kernel then takes
// the CPU from all real-time tasks, the simulator's included, for milliseconds.
//
// No lost wake-up (the waker skips FUTEX_WAKE when nobody is registered), by the classic
// pairing of two seq_cst accesses on each side:
//   waiter: step_waiters += 1; load step_seq;  if still `seen`: FUTEX_WAIT(seen); −= 1
//   waker:  step_seq += 1;     load step_waiters; if non-zero: FUTEX_WAKE
// In the single total order of seq_cst operations either the waiter's increment comes before
// the waker's load (the waker sees a waiter and wakes), or the waker's increment of step_seq
// comes before the waiter's load (the waiter sees the new value and does not sleep). A waiter
// between its load and the kernel's queueing is covered by FUTEX_WAIT itself: the kernel
// compares the word with `seen` under its bucket lock and returns at once if it changed.
// The caller reads `seen` (acquire) before it checks its own condition (a slot's
// state_cycle), so a step published after that check changes the word it sleeps on.
// A client killed inside the wait leaves step_waiters too high: the simulator then calls
// FUTEX_WAKE once per step for nothing (the cost of the old per-slot scheme divided by the
// module count), never a missed wake.
enum class StepWait : std::uint8_t {
    changed,    // step_seq already differed from `seen`: did not sleep
    woken,      // slept and was woken (or interrupted: the caller re-checks anyway)
    timed_out,  // slept for the whole timeout_ns
};

// The futex pairing above on any word and its waiter count (both in the shared segment).
inline StepWait wait_word(std::atomic<std::uint32_t>& word, std::atomic<std::uint32_t>& waiters,
                          std::uint32_t seen, std::int64_t timeout_ns) noexcept {
    static_assert(sizeof(std::atomic<std::uint32_t>) == sizeof(std::uint32_t));
    static_assert(std::atomic<std::uint32_t>::is_always_lock_free);
    if (timeout_ns <= 0) return StepWait::timed_out;
    StepWait result = StepWait::changed;
    waiters.fetch_add(1, std::memory_order_seq_cst);
    if (word.load(std::memory_order_seq_cst) == seen) {
        timespec ts{static_cast<time_t>(timeout_ns / 1'000'000'000), static_cast<long>(timeout_ns % 1'000'000'000)};
        if (::syscall(SYS_futex, &word, FUTEX_WAIT, seen, &ts, nullptr, 0) == 0)
            result = StepWait::woken;
        else
            result = errno == ETIMEDOUT ? StepWait::timed_out : errno == EAGAIN ? StepWait::changed : StepWait::woken;
    }
    waiters.fetch_sub(1, std::memory_order_release);
    return result;
}

inline bool wake_word(std::atomic<std::uint32_t>& word, std::atomic<std::uint32_t>& waiters) noexcept {
    word.fetch_add(1, std::memory_order_seq_cst);
    if (waiters.load(std::memory_order_seq_cst) == 0) return false;
    ::syscall(SYS_futex, &word, FUTEX_WAKE, INT_MAX, nullptr, nullptr, 0);
    return true;
}

inline StepWait wait_step(SegmentHeader& h, std::uint32_t seen, std::int64_t timeout_ns) noexcept {
    return wait_word(h.step_seq, h.step_waiters, seen, timeout_ns);
}

// The simulator, after it has written every slot's state for the new cycle (and when it
// stops): advances step_seq and wakes the clients blocked in wait_step, with one FUTEX_WAKE
// for the whole arm and none at all when nobody waits. True if it called FUTEX_WAKE.
inline bool announce_step(SegmentHeader& h) noexcept {
    if (!wake_word(h.step_seq, h.step_waiters)) return false;
    h.step_wakes.fetch_add(1, std::memory_order_relaxed);
    return true;
}

// The lock-step simulator: sleep until a client announces a command (or an enable or a
// disable) after `seen` (read, acquire, before the simulator checked the slots), or timeout_ns.
inline StepWait wait_command(SegmentHeader& h, std::uint32_t seen, std::int64_t timeout_ns) noexcept {
    return wait_word(h.command_seq, h.command_waiters, seen, timeout_ns);
}

// A client, after its store to command_cycle or enabled: wakes the simulator if it
// sleeps in wait_command (one FUTEX_WAKE then; none while the arm is busy stepping).
inline void announce_command(SegmentHeader& h) noexcept { wake_word(h.command_seq, h.command_waiters); }

}  // namespace vdc::drv::sim
