// The master's life: start-up, the real-time loop, the stop. main() and the tests use this.
#pragma once
#include <memory>
#include <vector>

#include "vdcbus/master/log_writer.hpp"
#include "vdcbus/master/master.hpp"
#include "vdcbus/master/startup.hpp"

namespace vdc::master {

class Master {
public:
    Master(const MasterOptions& o, drv::Transport& transport, const drv::Address& group);
    ~Master();

    // Discovery, descriptor read, assembly (+ check against --robot), CONFIGURE, log thread.
    // Throws MasterError.
    void start_up();
    // mlockall, SCHED_FIFO, affinity for the calling (real-time) thread; refusals are
    // printed and the master runs on.
    void apply_realtime();
    // ENABLE every module (the last step before the first cycle). Throws MasterError(1).
    void enable();
    // Real-time loop on the calling thread until max_cycles ran or a module is lost.
    CycleOutcome run(std::uint64_t max_cycles);
    // After run(): DISABLE (normal end) or STOP (failure) to every module, the summary, the
    // JSON file. Returns the exit code (0, or 1 with the reason in summary().stopped_reason).
    int finish(const CycleOutcome& last);

    // "module m3 (address 3) lost: no A reply for 4 cycles"
    std::string describe(const CycleOutcome& o) const;

    const std::vector<ModuleInfo>& modules() const { return modules_; }
    MasterRuntime& runtime() { return *rt_; }
    const RunSummary& summary() const { return summary_; }

private:
    MasterOptions o_;
    Bus bus_;
    std::vector<ModuleInfo> modules_;
    std::unique_ptr<MasterRuntime> rt_;
    std::unique_ptr<rt::SpscRing<CycleRecord>> ring_;
    std::unique_ptr<LogWriter> log_;
    RunSummary summary_;
};

// Everything: start-up, enable, run for the duration, finish. Returns the exit code and
// prints the reason of a failure on stderr.
int run_master(const MasterOptions& o, drv::Transport& transport, const drv::Address& group);

}  // namespace vdc::master
