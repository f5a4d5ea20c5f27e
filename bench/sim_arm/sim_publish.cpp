// bench_sim_publish: what the virtual arm's publish costs per step for 12 modules.
//
//   publish/waiters:0     SimServer::publish, nobody waiting (the normal case: no system call)
//   publish/waiters:12    the same with 12 clients registered on the step word (one FUTEX_WAKE)
//   per_slot_wakes:12     the per-slot scheme this replaced: the same 12 state writes, then one
//                         FUTEX_WAKE per slot whether or not anybody waits
//   futex_wake_loop:12    12 bare FUTEX_WAKE calls on a shared word nobody waits on
//   arm_step:12           one 1 ms MuJoCo step of the same arm (RK4, 1 substep), for scale
//
// Waiters are registered by count only (no thread sleeps in the kernel), so the wake costs
// the system call alone, as it does in the arm when a client has registered but not yet slept.
// After the table it prints the ratios of the same run. Options: Google Benchmark's
// (--benchmark_filter=..., --benchmark_min_time=...).
#include <benchmark/benchmark.h>
#include <linux/futex.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <climits>
#include <cstdio>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "vdcbus/drivers/shared_segment.hpp"
#include "vdcbus/drivers/sim_arm.hpp"
#include "vdcbus/drivers/sim_server.hpp"
#include "vdcbus/robot/robot_file.hpp"

namespace {

namespace sim = vdc::drv::sim;
constexpr int modules = 12;

// One arm, segment and server for the whole run (building the MuJoCo model takes a while).
struct Fixture {
    vdc::RobotDescription robot;
    vdc::drv::SimArm arm;
    sim::SharedSegment seg;
    vdc::drv::SimServer server;
    std::vector<double> tau;

    Fixture()
        : robot(vdc::replicate_module(vdc::load_robot_file(std::string(VDCBUS_SOURCE_DIR) + "/robots/demo6.yaml"),
                                      modules)),
          arm(robot, vdc::drv::SimArmOptions{1e-3, 1}),
          seg(sim::SharedSegment::create("vdc-bench-sim-" + std::to_string(::getpid()), modules, 1e-3,
                                         sim::ClockMode::lockstep)),
          server(arm, seg, robot, vdc::drv::SimServerOptions{}),
          tau(modules, 0.1) {}
};

Fixture& fixture() {
    static Fixture f;
    return f;
}

void futex_wake(std::atomic<std::uint32_t>& word) {
    ::syscall(SYS_futex, &word, FUTEX_WAKE, INT_MAX, nullptr, nullptr, 0);
}

void BM_Publish(benchmark::State& state) {
    auto& f = fixture();
    auto& h = f.seg.segment().header;
    h.step_waiters.store(static_cast<std::uint32_t>(state.range(0)));
    const std::uint64_t wakes0 = h.step_wakes.load();
    std::uint64_t cycle = 0;
    for (auto _ : state) f.server.publish(++cycle, f.tau.data());
    h.step_waiters.store(0);
    state.counters["wakes_per_publish"] =
        static_cast<double>(h.step_wakes.load() - wakes0) / static_cast<double>(state.iterations());
}
BENCHMARK(BM_Publish)->Name("publish")->ArgName("waiters")->Arg(0)->Arg(modules);

// The same work as the per-slot scheme's publish: every slot's state, the header, then a
// FUTEX_WAKE on each slot's state_seq.
void BM_PerSlotWakes(benchmark::State& state) {
    auto& f = fixture();
    auto& seg = f.seg.segment();
    std::uint64_t cycle = 0;
    for (auto _ : state) {
        ++cycle;
        for (int k = 0; k < modules; ++k)
            sim::write_state(seg.slots[k], {cycle, f.arm.position(k), f.arm.velocity(k), f.tau[static_cast<std::size_t>(k)]});
        seg.header.sim_time.store(static_cast<double>(cycle) * 1e-3, std::memory_order_relaxed);
        seg.header.cycle.store(cycle, std::memory_order_release);
        for (int k = 0; k < modules; ++k) futex_wake(seg.slots[k].state_seq);
    }
}
BENCHMARK(BM_PerSlotWakes)->Name("per_slot_wakes")->ArgName("slots")->Arg(modules);

void BM_FutexWakeLoop(benchmark::State& state) {
    auto& seg = fixture().seg.segment();
    for (auto _ : state)
        for (int k = 0; k < modules; ++k) futex_wake(seg.slots[k].state_seq);
}
BENCHMARK(BM_FutexWakeLoop)->Name("futex_wake_loop")->ArgName("calls")->Arg(modules);

void BM_ArmStep(benchmark::State& state) {
    auto& f = fixture();
    for (auto _ : state) f.arm.step_period(f.tau.data());
}
BENCHMARK(BM_ArmStep)->Name("arm_step")->ArgName("modules")->Arg(modules)->Unit(benchmark::kMicrosecond);

// Prints the table as usual and keeps each benchmark's CPU time per iteration (ns).
class Collector : public benchmark::ConsoleReporter {
public:
    explicit Collector(OutputOptions o) : ConsoleReporter(o) {}
    std::map<std::string, double> ns;
    void ReportRuns(const std::vector<Run>& runs) override {
        for (const auto& r : runs)
            if (r.run_type == Run::RT_Iteration && !r.error_occurred)
                ns[r.benchmark_name()] = r.GetAdjustedCPUTime() * 1e9 / benchmark::GetTimeUnitMultiplier(r.time_unit);
        ConsoleReporter::ReportRuns(runs);
    }
};

}  // namespace

int main(int argc, char** argv) {
    benchmark::Initialize(&argc, argv);
    if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 2;
    // Colour only on a terminal (a custom reporter does not get --benchmark_color=auto).
    Collector rep(::isatty(STDOUT_FILENO) ? benchmark::ConsoleReporter::OO_ColorTabular
                                          : benchmark::ConsoleReporter::OO_Tabular);
    benchmark::RunSpecifiedBenchmarks(&rep);
    benchmark::Shutdown();
    auto get = [&](const char* n) { auto it = rep.ns.find(n); return it == rep.ns.end() ? 0.0 : it->second; };
    const double p0 = get("publish/waiters:0"), p12 = get("publish/waiters:12"),
                 old = get("per_slot_wakes/slots:12"), loop = get("futex_wake_loop/calls:12"),
                 step = get("arm_step/modules:12");
    std::printf("\nper step, 12 modules (CPU time):\n");
    if (p0 > 0 && loop > 0)
        std::printf("  publish, nobody waiting      %8.0f ns  = 1/%.0f of 12 FUTEX_WAKE calls (%.0f ns)\n", p0,
                    loop / p0, loop);
    if (p0 > 0 && p12 > 0)
        std::printf("  publish, 12 waiters          %8.0f ns  = %.1f x nobody waiting\n", p12, p12 / p0);
    if (p0 > 0 && old > 0)
        std::printf("  per-slot wakes (replaced)    %8.0f ns  = %.0f x publish nobody waiting, %.1f x with waiters\n",
                    old, old / p0, p12 > 0 ? old / p12 : 0.0);
    if (step > 0 && p0 > 0 && old > 0)
        std::printf("  against one 1 ms arm step    %.2f %% now, %.1f %% with per-slot wakes (MuJoCo step %.1f us)\n",
                    100.0 * p0 / step, 100.0 * old / step, step * 1e-3);
    return 0;
}
