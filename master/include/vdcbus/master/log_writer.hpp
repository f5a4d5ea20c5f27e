// The non-real-time side of the log: a thread pops CycleRecords from the ring, writes the
// per-cycle CSV, keeps the statistics, prints at most one console line a second, and at the
// end produces the JSON summary (columns and fields: docs/master.md, "Outputs").
#pragma once
#include <atomic>
#include <mutex>
#include <cstdio>
#include <optional>
#include <span>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "vdcbus/master/cycle_record.hpp"
#include "vdcbus/master/master_counters.hpp"
#include "vdcbus/master/recovery_event.hpp"
#include "vdcbus/master/statistics.hpp"
#include "vdcbus/rt/spsc_ring.hpp"

namespace vdc::master {

struct RunSummary {
    std::size_t modules = 0;
    double rate_hz = 0.0;
    double duration_s = 0.0;
    std::uint64_t cycles = 0;
    std::uint64_t missed_deadlines = 0;
    double comm_p50 = 0, comm_p99 = 0, comm_p999 = 0, comm_max = 0;
    double wake_p50 = 0, wake_p99 = 0, wake_max = 0;
    std::uint64_t lost_replies = 0;
    std::vector<std::uint64_t> lost_per_module;
    std::vector<std::string> module_names;
    double tracking_rms = 0, tracking_max = 0, tracking_rms_first = 0, tracking_rms_second = 0;
    std::string controller, profile;
    std::string bus;  // "eth" or "can"
    std::optional<std::string> stopped_reason;
    std::optional<std::string> lost_module;
    std::uint64_t late_replies = 0;
    std::vector<std::uint64_t> late_per_module;
    std::uint64_t rejected_frames = 0;
    std::uint64_t records_dropped = 0;
    MasterCounters master_side;  // JSON "master_side" (docs/master.md)
    // Recovery: cycles the arm was held (excluded from the timing and tracking figures above),
    // whether the run ended held, and the events in order.
    std::uint64_t held_cycles = 0;
    bool ended_held = false;
    std::string on_loss;
    std::vector<RecoveryEvent> events;
};
// The JSON summary (keys in docs/master.md's order) and its text as support::write_json
// writes it (2-space indent, final newline).
nlohmann::ordered_json summary_object(const RunSummary& s);
std::string summary_json(const RunSummary& s);

class LogWriter {
public:
    // csv_path empty: no CSV. Throws std::runtime_error if the CSV cannot be created.
    // expected_cycles: the run's length; the statistics' samples (24 bytes a cycle) are reserved
    // for it here, before mlockall, so the master's memory stays flat while it runs.
    LogWriter(rt::SpscRing<CycleRecord>& ring, std::size_t n, const std::string& csv_path, bool console,
              std::size_t expected_cycles = 0);
    ~LogWriter();
    void start();
    // Drain the ring, join the thread and fill the statistics part of `s`.
    void finish(RunSummary& s);

    // The run so far for the live status (docs/master.md, "Live status"), from any non-real-time
    // thread: the last cycle's record, counts since the start, and percentiles of the last
    // `window` cycles. `names`/`stations` label the modules. Takes the logger's lock briefly.
    nlohmann::ordered_json live_status(std::span<const std::string> names, std::span<const std::string> stations,
                                       std::size_t window) const;

private:
    void run();
    void consume(const CycleRecord& r);

    rt::SpscRing<CycleRecord>& ring_;
    std::size_t n_;
    std::FILE* csv_ = nullptr;
    bool console_;
    std::atomic<bool> stop_{false};
    std::thread thread_;
    std::vector<double> comm_us_, wake_us_;
    TrackingStats tracking_;
    std::uint64_t cycles_ = 0, missed_ = 0, late_ = 0, rejected_ = 0, held_ = 0;
    std::vector<std::uint64_t> lost_, late_per_;
    std::int64_t last_console_ns_ = 0;
    std::uint64_t console_missed_ = 0;
    // The live status' share: consume() holds it per record, live_status() while it copies.
    mutable std::mutex live_mutex_;
    CycleRecord last_{};
    std::vector<std::uint32_t> last_fault_bits_;  // per module: the bits of its last fault (0: none)
};

}  // namespace vdc::master
