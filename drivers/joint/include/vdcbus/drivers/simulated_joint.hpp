// JointHardware over vdc-sim-arm's shared-memory segment: what a module daemon uses in place
// of an amplifier when the arm is simulated. One instance per module (slot index k, 0-based).
//
// Lock-step clock: read() returns the state at the start of the simulator's current cycle;
// command_torque() tags the torque with the cycle of the last read() (or the current cycle if
// nothing was read yet), and the simulator steps once every enabled module's tag matches. A
// torque answering an old cycle is ignored by the simulator, never applied to a later one.
// So that a daemon driven by a master's packets never reads the same cycle twice (its torque
// would then answer a cycle already stepped, and the simulator would wait in vain), read()
// in lock-step waits for the step its last command completes: at most lockstep_read_wait,
// then it returns the sample it has. The default is a quarter period: the step follows the
// last module's torque within microseconds, and a step that takes longer is waiting for a
// module that is a step behind, which acts only after the master's next exchange. Waiting
// for that (the earlier default was 100 ms) kept this module's A reply past the master's
// deadline in every cycle, one step ahead of the others for good, until the master stopped
// the arm; returning the current state instead lets the next torque for the same cycle
// replace the first, and the arm steps with all modules in step again (the master cycle in
// which that happens has no arm step). This is the only wait in the class and only in
// lock-step.
//
// The wait blocks on the arm's one step word (sim::wait_step on header.step_seq), not on the
// slot: several SimulatedJoint objects of one process (a host serving many module nodes from
// one thread), or of many, all wait on the same word, and the simulator makes at most one
// FUTEX_WAKE per step for the whole arm, and none when nobody waits. Each object keeps its
// own mapping of the segment and touches only its own slot (plus the shared header words),
// so objects on different slots may live in different threads; one object is not
// thread-safe.
//
// A simulated CAN drive (vdc-drive-sim) uses the other tag, LockstepTag::awaited_cycle: its
// torque is for the cycle the simulator awaits (or, within a tenth of a period of its last,
// for that one's: two commands so close, a brake release's pair, are one interval). Its
// torques come with the modules' RPDOs at D, the arm steps when the last is in, and the SYNC
// that samples comes later: its read() waits (at most lockstep_read_wait) for the step of the
// last torque, so every drive's sample of a master cycle is of the same step. (Tagged with the
// cycle of their own last sample, drives whose SYNCs, each with its torque, came one after the
// other settled one step apart for good: the first ones waited for the step the last one's
// SYNC completed, and each sample of the chain then mixed two steps.)
#pragma once
#include <string>

#include "vdcbus/drivers/joint_hardware.hpp"
#include "vdcbus/drivers/shared_segment.hpp"

namespace vdc::drv {

// What the lock-step read wait did, counted per SimulatedJoint (diagnostics, plain counters
// of the owning thread).
struct LockstepWaitStats {
    std::uint64_t waits = 0;      // read()s that waited for the step their last command completes
    std::uint64_t gave_up = 0;    // ... of which returned without it (lockstep_read_wait passed)
    std::uint64_t blocked = 0;    // futex waits on the step word (after the 50 us poll)
    std::uint64_t timed_out = 0;  // ... of which slept to their end: the read wait or the heartbeat's
                                  //     staleness limit passed, no step came
    std::uint64_t skipped = 0;    // read()s that did not wait: their thread gave up on that step already
};

// Which lock-step cycle a torque answers (see above).
enum class LockstepTag : std::uint8_t {
    last_read,      // the cycle of the last read() (a module daemon: its torque answers its sample)
    awaited_cycle,  // the cycle the simulator awaits now (a drive's torque from an RPDO)
};

class SimulatedJoint final : public JointHardware {
public:
    // Opens /dev/shm/<shm_name>; std::runtime_error if it is missing, of another version, or
    // `module_index` is not below the simulator's module count.
    SimulatedJoint(const std::string& shm_name, unsigned module_index);
    ~SimulatedJoint() override;  // detaches: torque off, brake engaged
    SimulatedJoint(const SimulatedJoint&) = delete;
    SimulatedJoint& operator=(const SimulatedJoint&) = delete;

    bool read(JointReading& out) noexcept override;
    bool command_torque(double torque) noexcept override;
    bool enable() noexcept override;
    void disable() noexcept override;
    void set_brake(bool engaged) noexcept override;
    FaultBits faults() const noexcept override;
    void clear_faults() noexcept override;
    // Written to the slot: the simulator enforces it (sim_segment.hpp, ModuleSlot::watchdog_ns).
    void set_command_watchdog(std::int64_t timeout_ns) noexcept override;

    unsigned index() const noexcept { return index_; }
    // Simulator cycle now running or awaited (lock-step: the one whose torques it waits for).
    std::uint64_t simulator_cycle() const noexcept;
    double period_s() const noexcept { return seg_.segment().header.period_s; }
    void set_lockstep_read_wait(std::int64_t ns) noexcept { lockstep_read_wait_ns_ = ns; }
    void set_lockstep_tag(LockstepTag t) noexcept { tag_ = t; }
    const LockstepWaitStats& lockstep_wait_stats() const noexcept { return wait_stats_; }

private:
    bool simulator_running() const noexcept;
    std::int64_t heartbeat_limit_ns() const noexcept;  // a heartbeat older than this: simulator gone

    sim::SharedSegment seg_;
    sim::ModuleSlot* slot_;
    unsigned index_;
    std::uint64_t last_read_cycle_ = ~0ull;
    std::uint64_t last_command_tag_ = ~0ull;
    std::int64_t last_command_ns_ = 0;  // CLOCK_MONOTONIC of the last command_torque()
    std::int64_t lockstep_read_wait_ns_;  // a quarter of the segment's period
    LockstepTag tag_ = LockstepTag::last_read;
    LockstepWaitStats wait_stats_;
};

}  // namespace vdc::drv
