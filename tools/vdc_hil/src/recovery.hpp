// The recovery records of vdc-hil's summary (docs/hil.md, "Recovery records"): for every hot
// swap, how long the arm took from the kill to the master's hold, to every brake, to the
// resume and to tracking again, from vdc-hil's own time stamps, the master's events and the
// master's per-cycle log; for every master restart, how long until the new master ran the arm.
// Pure: no clock, no processes; every time is CLOCK_MONOTONIC ns (rt::now_ns, the master's t_ns).
#pragma once
#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

namespace vdc::hil {

// One entry of the master's `events` (docs/master.md).
struct MasterEvent {
    std::string event;  // hold, replacement_refused, replacement_accepted, resumed
    std::int64_t t_ns = 0;
    std::int64_t cycle = 0;
    std::optional<int> address;
    nlohmann::json raw;  // the whole object, copied into the record
};

// The master report's `events`, in their order; empty if it has none. Entries without an
// integer t_ns and cycle are skipped.
std::vector<MasterEvent> master_events(const nlohmann::json& master_report);

// The master's --cycle-log reduced to tracking: per row the cycle, Σ_k (q_des_k − q_k)² and the held
// flag (0 where the log has no `held` column), found by column name.
struct TrackingLog {
    std::size_t joints = 0;
    std::vector<std::int64_t> cycle;
    std::vector<double> sum_sq;
    std::vector<std::uint8_t> held;
    std::size_t rows() const noexcept { return cycle.size(); }
};
TrackingLog read_tracking_log(const std::string& master_csv);

// RMS tracking error over the rows [from, to) that are not held, as the master computes
// tracking_rms_rad: sqrt(Σ e² / (rows · joints)). nullopt when no row counts.
std::optional<double> tracking_rms(const TrackingLog& log, std::size_t from, std::size_t to);

// The window of time_to_tracking_s, in cycles.
inline constexpr std::size_t kTrackingWindowCycles = 100;

// What vdc-hil saw of one swap.
struct SwapObservation {
    int module = 0;
    std::string module_name;
    std::string serial_before;
    std::int64_t enabled_ns = 0;  // the arm first enabled: the zero of every *_at_s
    std::int64_t killed_ns = 0;
    std::optional<std::int64_t> spare_started_ns;
    std::optional<std::int64_t> braked_ns;  // every module's applied torque 0, brake on
    // The master's events and the log rows of this swap end here (the next swap's kill).
    std::optional<std::int64_t> until_ns;
    double period_s = 1e-3;
};

// The record: module, module_name, killed_at_s, spare_started_at_s, time_to_hold_s,
// time_to_brake_s, time_held_s, time_to_resume_s, time_to_tracking_s, tracking_rms_before_rad,
// tracking_rms_after_rad, serial_before, serial_after, replacement ("accepted", "refused" or
// null), master_events. Whatever cannot be measured is null. A log row's time is that of the
// nearest master event of the swap plus (cycle − event's cycle) periods.
nlohmann::json recovery_record(const SwapObservation& swap, const std::vector<MasterEvent>& events,
                               const TrackingLog* log);

// What vdc-hil saw of one master restart.
struct RestartObservation {
    std::int64_t enabled_ns = 0;
    std::int64_t killed_ns = 0;
    std::optional<std::int64_t> new_master_started_ns;
    std::optional<std::int64_t> running_ns;  // every module enabled again at the arm
    int first_master_pid = 0;
    nlohmann::json first_master_exit;  // {signal} / {exit_code}
    int new_master_pid = 0;
    std::vector<int> daemon_pids;  // the module side's processes when the master was killed
};

// killed_at_s, new_master_started_at_s, time_to_running_s, first_master_pid, first_master_exit,
// new_master_pid, daemon_pids_at_kill.
nlohmann::json master_restart_record(const RestartObservation& r);

}  // namespace vdc::hil
