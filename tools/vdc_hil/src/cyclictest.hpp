// cyclictest (rt-tests) as a reference for vdc-master's wake-up latency: started as a child
// process alongside the master, with the master's SCHED_FIFO priority, CPU, period and cycle
// count, and summarised from its latency histogram with the master's percentile convention, so
// that a report can give the master's wake-up p99 as a ratio to cyclictest's on the same machine
// in the same run.
//
// Both measure the same thing: the lateness of a SCHED_FIFO thread woken by clock_nanosleep
// (CLOCK_MONOTONIC, TIMER_ABSTIME) at each absolute deadline of a fixed period. cyclictest's
// samples are whole microseconds (it truncates to µs; its histogram has 1 µs buckets), the
// master's are exact to the nanosecond: a cyclictest percentile is up to 1 µs below the exact one.
#pragma once
#include <sys/types.h>

#include <chrono>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "process.hpp"

namespace vdc::hil {

struct CyclictestOptions {
    int priority = 80;         // SCHED_FIFO priority of the measuring thread (--priority), as vdc-master's
    int cpu = 1;               // its CPU (--affinity), as vdc-master's --cpu
    int interval_us = 1000;    // wake-up period (--interval), 1e6 / vdc-master's --rate
    // Run time: cyclictest runs round(duration_s·1e6 / interval_us) wake-ups (--loops), as the
    // master runs round(duration·rate) cycles; 0 = until stop().
    double duration_s = 10.0;
    bool mlockall = true;      // --mlockall, as the master
    int histogram_us = 10000;  // --histogram: 1 µs buckets [0, histogram_us); later samples are overflows
    // false: --default-system, cyclictest leaves /dev/cpu_dma_latency alone, so the master runs
    // under the same power management as without cyclictest. true: cyclictest's own tuning.
    bool tune_system = false;
    std::string binary = "cyclictest";
    // Where the histogram (cyclictest-hist.txt) and cyclictest's output (cyclictest.log) go;
    // empty: a temporary directory, removed by the destructor.
    std::string work_dir;
};

struct CyclictestResult {
    double p50_us = 0.0, p99_us = 0.0, max_us = 0.0;
    std::uint64_t samples = 0;    // every wake-up, overflows included
    std::uint64_t overflows = 0;  // wake-ups later than the histogram (≥ histogram_us)
};

// Parses what cyclictest writes with --histogram (to --histfile or stdout): lines
// "BUCKET COUNT [COUNT…]" (one count column per thread; the columns are summed), then
// "# Max Latencies: …" and "# Histogram Overflows: …" (per thread; the maximum and the sum are
// taken). Percentiles are nearest rank, as support::percentile (rt/include/vdcbus/support/percentile.hpp):
// the smallest sample with at least p % of all samples at or below it, i.e. the bucket where the
// cumulative count first reaches ceil(p/100 · samples). Overflows rank above every bucket; a
// percentile that falls among them is reported as max_us (the only overflow value known, an upper
// bound). max_us is cyclictest's own maximum. Throws std::runtime_error on text that is not a
// complete histogram (no buckets, no samples, or no "# Max Latencies" line).
CyclictestResult parse_cyclictest_histogram(std::string_view text);

class Cyclictest {
public:
    explicit Cyclictest(CyclictestOptions options);
    Cyclictest(const Cyclictest&) = delete;
    Cyclictest& operator=(const Cyclictest&) = delete;
    ~Cyclictest();  // SIGKILLs a cyclictest still running; removes a temporary work_dir

    // The command line for these options, writing its histogram to histfile.
    static std::vector<std::string> command(const CyclictestOptions& options, const std::string& histfile);

    // Starts cyclictest (own process group, PR_SET_PDEATHSIG, as every vdc-hil child). Throws
    // std::runtime_error if it cannot be run or the options are invalid.
    void start();
    bool running();
    // Waits up to `wait` for cyclictest to finish on its own (its --loops), then stops it
    // (SIGTERM: it writes its histogram and exits; SIGKILL after `grace`) and parses the
    // histogram. Throws std::runtime_error if it was not started, failed on its own, or left no
    // complete histogram (the message has the end of its output).
    CyclictestResult stop(std::chrono::milliseconds wait = std::chrono::milliseconds(0),
                          std::chrono::milliseconds grace = std::chrono::milliseconds(2000));

    const CyclictestOptions& options() const noexcept { return options_; }
    const std::vector<std::string>& argv() const noexcept { return argv_; }
    const std::string& histogram_path() const noexcept { return histfile_; }
    const std::string& log_path() const noexcept { return log_; }
    pid_t pid() const noexcept { return child_ ? child_->pid() : -1; }

private:
    CyclictestOptions options_;
    std::string dir_, histfile_, log_;
    bool temporary_dir_ = false;
    std::vector<std::string> argv_;
    std::unique_ptr<Child> child_;
};

}  // namespace vdc::hil
