// The soak figures of a run (docs/hil.md, "soak"; docs/results.md, "Soak"): the resident memory
// of every process vdc-hil started, sampled from the arm's enable to the end, the real-time
// loops' heap allocations from each program's report, and the master's lost replies per
// minute with their trend. And the checks `./vdcbus soak` and `vdc-hil --soak-check` apply.
#pragma once
#include <sys/types.h>

#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace vdc::hil {

// VmRSS and VmHWM (KiB) of a process from /proc/PID/status; nullopt once it is gone.
struct ProcMemory {
    std::int64_t rss_kib = 0;
    std::int64_t hwm_kib = 0;
};
std::optional<ProcMemory> read_proc_memory(pid_t pid);

// The master's per-cycle log (--cycle-log CSV) read as it grows: complete lines only, the cycles
// and the sum of the lost_replies column so far. A file not there yet reads as nothing.
class MasterLogTail {
public:
    explicit MasterLogTail(std::string path) : path_(std::move(path)) {}
    // Reads what was appended since the last call. Throws std::runtime_error naming the file
    // when the header has no lost_replies column or a field is not a number.
    void poll();
    std::uint64_t cycles() const noexcept { return cycles_; }
    std::uint64_t lost() const noexcept { return lost_; }
    const std::string& path() const noexcept { return path_; }

private:
    std::string path_;
    std::uint64_t offset_ = 0;
    std::string partial_;  // a line not yet complete
    std::optional<std::size_t> lost_column_;
    std::uint64_t cycles_ = 0, lost_ = 0;
};

// The Theil-Sen slope of y over t: the median (support::percentile, p50) of the slopes of every
// pair of points with different t. Robust to bursts: a few intervals with many lost replies do
// not make a trend. 0 for fewer than two distinct t.
double theil_sen_slope(std::span<const double> t, std::span<const double> y);

struct SoakBounds {
    // RSS may grow by at most this much from the start sample (at the end and at its maximum):
    // 256 pages, room for the page-granular growth of stdio and log buffers and a thread's
    // first heap arena pages, far below the 24 bytes a cycle (86 MiB an hour at 1 kHz) that
    // any per-cycle growth would show.
    std::int64_t rss_growth_kib = 1024;
    // The lost-reply rate's trend (Theil-Sen slope × the run's minutes) may rise by at most
    // max(this, loss_trend_fraction × the mean rate) lost replies per minute over the run.
    double loss_trend_per_min = 6.0;
    double loss_trend_fraction = 0.5;
};

class SoakSampler {
public:
    // sample_every_s: the series' spacing; rate_hz: the master's, to turn cycles into time.
    SoakSampler(double sample_every_s, double rate_hz);

    // A process to sample (role: sim, module-host, daemon, master; module: the daemon's module).
    void add_process(const std::string& role, const std::string& name, pid_t pid, int module = 0);
    void set_master_log(const std::string& path);

    // The start sample (called when the arm is first enabled), then tick() as often as the
    // supervision loop runs: a series sample every sample_every_s; in the final stretch (the
    // last seconds of the run) the end values are also refreshed every 0.1 s, so the master's
    // end is read just before it exits. end() takes the end sample of what still runs.
    void start(std::int64_t now_ns);
    void tick(std::int64_t now_ns, bool final_stretch);
    void end(std::int64_t now_ns);
    bool started() const noexcept { return start_ns_ >= 0; }

    // The "soak" object (docs/hil.md). The reports give each process's rt_allocations: master
    // (its --json), arm (vdc-sim-arm's), module_diagnostics (vdc-moduled's, one per module).
    // Reads the rest of the master's log first (call it after the master has exited).
    nlohmann::json report(const nlohmann::json& master, const nlohmann::json& arm, const nlohmann::json& module_diagnostics,
                          const SoakBounds& bounds = {});

private:
    struct Process {
        std::string role, name;
        pid_t pid = -1;
        int module = 0;
        std::vector<double> t_s;
        std::vector<std::int64_t> rss_kib;
        std::optional<ProcMemory> first, last;
        double last_t_s = 0.0;
        std::int64_t max_rss_kib = 0;
        std::string error;
    };
    struct LossPoint {
        std::uint64_t cycles = 0, lost = 0;
    };
    void read_all(std::int64_t now_ns, bool series);
    void poll_log(bool series);

    double every_s_, rate_hz_;
    std::vector<Process> procs_;
    std::optional<MasterLogTail> log_;
    std::string log_error_;
    std::vector<LossPoint> loss_;
    std::int64_t start_ns_ = -1, next_ns_ = 0, next_dense_ns_ = 0, end_ns_ = -1;
};

// What breaks the bounds in a "soak" object, one line each (empty: it passes): any process's
// rt_allocations above 0 or unknown, an RSS growth past the bound, a rising lost-reply trend.
std::vector<std::string> soak_failures(const nlohmann::json& soak, const SoakBounds& bounds = {});

// The short table `./vdcbus soak` prints: per process RSS start/end/max, rt_allocations; the
// lost replies per minute first/last/slope.
std::string soak_table(const nlohmann::json& soak);

}  // namespace vdc::hil
