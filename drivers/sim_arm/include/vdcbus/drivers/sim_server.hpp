// vdc-sim-arm's loop: serves a SimArm to the module daemons through the shared segment.
//
// Lock-step clock: publish the state of cycle c, wait until every *enabled* module's command
// answers cycle c, step one period, c + 1. While no module is enabled the arm does not advance
// (nobody drives it, so time stands still: runs stay deterministic however slowly daemons
// boot). An enabled module that does not answer within command_timeout (wall clock) gets zero
// torque for that cycle; the cycle is counted in its missed_commands and its
// fault::missed_command bit is set.
// Real-time clock: ticks on an absolute CLOCK_MONOTONIC schedule. At tick c the state of time
// c·T is published and the latest torques are applied over [c·T, (c+1)·T) (a sampled drive:
// a torque computed from the state of tick c acts from tick c+1 at the latest). A command older
// than command_timeout is treated as missing (zero, counted), like an amplifier's own watchdog.
// Both: a disabled module gets zero torque; an engaged brake holds its joint (SimArm).
// The drive's watchdog (a slot's watchdog_ns, set by its client): an enabled module that sends
// no command for that long gets zero torque and its brake engaged, latched (fault
// command_watchdog) until its client disables; the lock-step loop stops waiting for it. The
// simulator enforces it, so a killed or frozen daemon cannot leave a torque on its joint.
#pragma once
#include <atomic>
#include <cstdint>
#include <optional>
#include <vector>

#include "vdcbus/rt/allocation_guard.hpp"
#include "vdcbus/rt/spsc_ring.hpp"

#include "vdcbus/drivers/plant_sensors.hpp"
#include "vdcbus/drivers/shared_segment.hpp"
#include "vdcbus/drivers/sim_arm.hpp"
#include "vdcbus/robot/robot_description.hpp"

namespace vdc::drv {

// One cycle's truth row (t, q[n], q̇[n], τ_applied[n]) as the loop hands it to the truth
// log's writer thread: fixed size, so the ring is allocated once.
struct TruthRow {
    static constexpr int kMaxJoints = 64;
    std::uint32_t width = 0;  // values used: 1 + 3n
    double v[1 + 3 * kMaxJoints];
};

struct SimServerOptions {
    sim::ClockMode clock = sim::ClockMode::lockstep;
    double period_s = 1e-3;
    double command_timeout_s = 0.1;
    double duration_s = 0.0;  // sim time to run; 0 = until stop
    bool record = false;      // keep per-cycle truth rows in memory (rows())
    // Or hand each row to this ring (its reader writes the CSV log while the arm runs: the
    // arm's memory stays flat however long it runs). Full: the row is dropped and counted.
    rt::SpscRing<TruthRow>* truth = nullptr;
};

// How fast a disabled module's torque reached zero at the arm (seed of the watchdog tests).
struct TorqueOffStats {
    std::uint64_t events = 0;                 // enabled → disabled transitions seen
    double max_disable_to_zero_s = 0.0;       // client's disable() → the arm applies zero
    double max_last_command_to_zero_s = 0.0;  // last torque command → the arm applies zero
    std::uint64_t watchdog_trips = 0;         // the drive's watchdog switched the torque off
    double max_last_command_to_trip_s = 0.0;  // last torque command → the watchdog's zero
};

struct SimRunSummary {
    std::uint64_t cycles = 0;
    double sim_time_s = 0.0;
    double wall_time_s = 0.0;
    std::uint64_t overruns = 0;  // real time: ticks whose step finished after the next tick
    std::uint64_t step_wakes = 0;  // FUTEX_WAKE calls: only for steps a client waited for
    std::vector<std::uint64_t> missed_commands, saturated, commands;
    std::vector<TorqueOffStats> torque_off;
    std::vector<double> final_q;
    // Heap allocations of the stepping loop (run(), from its start to its end; counted where
    // the binary links vdc_rt_allocation_counter), and the cycle and time of the first.
    std::uint64_t rt_allocations = 0;
    std::uint64_t rt_first_allocation_cycle = 0;
    std::int64_t rt_first_allocation_after_ns = -1;  // -1: none
    std::uint64_t truth_rows_dropped = 0;            // options.truth was full
};

class SimServer {
public:
    // `truth` gives the torque limits (limits.torque > 0 clips |τ|); arm and segment must
    // outlive the server and have the same module count.
    SimServer(SimArm& arm, sim::SharedSegment& segment, const RobotDescription& truth, const SimServerOptions& options);

    // Runs until `stop` is true or duration_s of sim time has passed. Sets header.running
    // while it runs and clears it at the end.
    SimRunSummary run(const std::atomic<bool>& stop);

    // Per-cycle truth, one row per cycle: t, q[n], q̇[n], τ_applied[n] (when options.record).
    const std::vector<double>& rows() const noexcept { return rows_; }
    int joints() const noexcept { return n_; }

    // What the loop does after every step: writes each slot's state as that of `cycle`
    // (position and velocity from the arm, `applied` torques; through the plant's sensors,
    // plant_sensors.hpp, when the arm's plant has sensor effects), then the header's cycle, then
    // announces the step on the arm's one futex word (sim::announce_step: FUTEX_WAKE only if
    // a client waits). Public for the benchmark; never call it while run() runs.
    void publish(std::uint64_t cycle, const double* applied) noexcept;

private:
    void observe_enable(int k, std::int64_t now_ns) noexcept;
    double decide_torque(int k, bool command_present) noexcept;
    // The drive's watchdog of slot k at time t: trips it (once) when it expired; true if tripped.
    bool check_watchdog(int k, std::int64_t now_ns) noexcept;
    // When slot k's watchdog expires (INT64_MAX: none armed, not enabled, or tripped already).
    std::int64_t watchdog_expiry(int k) const noexcept;
    void record_row(double t, const double* q, const double* qd, const double* tau);
    // Records the truth row of the coming period and steps the arm. τ in the row: the
    // command (ideal drive) or the drive's mean delivered torque over the period.
    void step_and_record();
    const double* applied() const noexcept { return arm_.drive_effects() ? arm_.applied_torques() : tau_.data(); }
    // The state last published for joint k (what its client reads).
    double reported_position(int k) const noexcept;
    double reported_velocity(int k) const noexcept;
    bool duration_reached(std::uint64_t cycle) const noexcept;
    void run_lockstep(const std::atomic<bool>& stop);
    void run_realtime(const std::atomic<bool>& stop);

    SimArm& arm_;
    sim::Segment& seg_;
    SimServerOptions opt_;
    int n_;
    std::vector<double> torque_limit_;
    std::vector<double> tau_;
    std::vector<std::uint32_t> was_enabled_;
    std::vector<std::uint8_t> tripped_;  // the drive's watchdog latched (cleared by a disable)
    std::vector<double> rows_;
    PlantSensors sensors_;
    bool sensors_started_ = false;
    std::vector<double> pre_q_, pre_qd_, mean_tau_;  // step_and_record with drive effects
    std::optional<rt::AllocationWatch> allocs_;  // while run() runs, checked once a cycle
    SimRunSummary sum_;
    std::uint64_t cycle_ = 0;
};

}  // namespace vdc::drv
