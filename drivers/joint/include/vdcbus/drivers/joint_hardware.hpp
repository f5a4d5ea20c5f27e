// The joint hardware interface: what a module daemon needs from its amplifier and encoder.
// One small abstract class so a user can write a driver for their own drive in one file
// (see docs/hardware.md, "Writing a driver for your amplifier").
//
// Contract for every implementation:
//  - Non-blocking: every call returns at once (no waiting on the bus, no locks a slower
//    thread can hold). A call that needs a bus transaction queues it and reports the result
//    through the next read()/faults().
//  - No allocation after construction: the daemon calls these from its real-time cycle.
//  - Units: rad, rad/s, N·m, at the joint (after the gear).
#pragma once
#include <cstdint>
#include <string>

namespace vdc::drv {

// Fault bits of a joint, OR-ed together. 0 = healthy.
using FaultBits = std::uint32_t;
namespace fault {
inline constexpr FaultBits none = 0;
inline constexpr FaultBits encoder = 1u << 0;          // position reading invalid or lost
inline constexpr FaultBits over_current = 1u << 1;     // amplifier current/torque limit tripped
inline constexpr FaultBits over_temperature = 1u << 2;
inline constexpr FaultBits position_limit = 1u << 3;   // end switch / hardware travel limit
inline constexpr FaultBits communication = 1u << 4;    // link to the amplifier (or simulator) lost
inline constexpr FaultBits missed_command = 1u << 5;   // the drive applied zero: a command came too late
inline constexpr FaultBits drive_internal = 1u << 6;   // anything else the amplifier reports
// The drive's own watchdog (set_command_watchdog): no command in time, torque off, brake on.
inline constexpr FaultBits command_watchdog = 1u << 7;
}  // namespace fault

// One sample of the joint's sensors.
struct JointReading {
    double position = 0.0;      // rad
    double velocity = 0.0;      // rad/s; meaningful only when has_velocity
    bool has_velocity = false;  // false: the caller differentiates the position itself
    std::uint64_t sample = 0;   // increases with every new sample the hardware produced
};

class JointHardware {
public:
    virtual ~JointHardware() = default;

    // Latest sensor sample. false: no valid sample (see faults()); `out` is left unchanged.
    virtual bool read(JointReading& out) noexcept = 0;

    // Torque to apply until the next command. The drive applies it only while enabled and
    // the brake is released; otherwise it applies zero. false: refused (not enabled, faulted
    // or not reachable).
    virtual bool command_torque(double torque) noexcept = 0;

    // Power the amplifier. false: refused (a fault other than missed_command is latched -
    // clear_faults() first - or the hardware is not reachable).
    virtual bool enable() noexcept = 0;
    // Torque off at once. Always succeeds locally; never refused.
    virtual void disable() noexcept = 0;

    // Holding brake: engaged = the joint is held mechanically; the drive applies no torque.
    virtual void set_brake(bool engaged) noexcept = 0;

    // Current fault bits (fault:: constants); 0 when healthy.
    virtual FaultBits faults() const noexcept = 0;
    // Acknowledge latched faults; those whose cause persists stay set.
    virtual void clear_faults() noexcept = 0;
    // Called at every wake-up of the daemon (at least every 20 ms), in every state, cycles or
    // not, and at once when wait_fd() is readable (`readable`, before the daemon serves its
    // sockets): a driver whose bus brings frames outside the cycle (a CAN drive's TPDOs after
    // its SYNC, heartbeats, EMCY) takes them here, off the path of the cycle's replies, so that
    // read() finds them taken and nothing piles up while no cycle runs. Default: nothing.
    virtual void poll(bool readable) noexcept { (void)readable; }
    // A descriptor that is readable when the driver has frames to take (-1: none). The daemon
    // watches it beside its own sockets and calls poll(true) when it is. It may change (a CAN
    // drive withdraws its socket once it knows the period and drains it itself): the daemon
    // compares it at every wake-up and follows.
    virtual int wait_fd() const noexcept { return -1; }
    // The cycle's period, from the master's configuration (the daemon calls it before the
    // first cycle, again when a new configuration changes it): a driver that times its own
    // bus traffic to the cycle (a CAN drive's SYNC) needs it. Default: nothing.
    virtual void set_cycle_period(std::int64_t period_ns) noexcept { (void)period_ns; }
    // The drive's own watchdog, for a drive that has one (an EtherCAT slave's SyncManager
    // watchdog, a CiA 402 drive's timeout): while enabled and no command_torque() comes for
    // `timeout_ns`, the drive itself switches the torque off, engages the brake and latches
    // fault::command_watchdog, whether or not the daemon is still alive. enable() starts the
    // count. The daemon sets it from its own watchdog at each configuration. Default: nothing
    // (the drive has none; the daemon's watchdog is then the only one).
    virtual void set_command_watchdog(std::int64_t timeout_ns) noexcept { (void)timeout_ns; }
    // When the driver wants its next poll(false) (CLOCK_MONOTONIC ns; INT64_MAX: no wish): the
    // daemon wakes by then. Default: no wish.
    virtual std::int64_t next_poll_ns() const noexcept { return INT64_MAX; }
    // One line of the driver's own counters and state for the daemon's exit report and its
    // JSON (what a user needs to tell a wiring fault from a drive fault). Never called from
    // the cycle: it may allocate. Default: empty.
    virtual std::string diagnostics() const { return {}; }
};

}  // namespace vdc::drv
