// bench_control_cycle: the control computation of one VDC cycle against KDL's centralised
// recursive Newton-Euler (ChainIdSolver_RNE::CartToJnt) on the same chain and the same states,
// both timed in the same run; prints the ratio vdc / kdl per chain length.
//
// (a) "vdc_<variant>": what vdc-master and the vdc-moduled daemons compute per period, in
//     process, with their data structures: the master's q̇ re-creation (compact16),
//     required_velocities (Step 2) and projection_torques (Step 6); every module's velocity
//     filter feed (module_node.cpp does it on each A), required_net_force (Step 4) and
//     joint_control_torque (Step 8). Models, working memory and the state sequence are built
//     before the timed loop, as the programs build theirs before their first cycle; the loop
//     allocates nothing (checked before the run). Not timed: frames, I/O, the trajectory.
// (b) "kdl_rne": ChainIdSolver_RNE::CartToJnt on the chain of tests/core/kdl_reference.hpp
//     (three segments per module), solver and arrays built before the loop.
//
// Both walk the same 1000-state sequence (one period of a smooth trajectory at 1 kHz), one
// state per iteration. Random chains come from the exactness tests' generator; before timing,
// the full32 torques are checked against KDL plus the drive terms (1e-9·(1 + |τ|)).
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <iostream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <numbers>
#include <span>
#include <string>
#include <vector>

#include "kdl_reference.hpp"
#include "random_robot.hpp"
#include "vdcbus/core/communication.hpp"
#include "vdcbus/core/control_gains.hpp"
#include "vdcbus/core/master_law.hpp"
#include "vdcbus/core/module_law.hpp"
#include "vdcbus/core/signal_recreation.hpp"
#include "vdcbus/protocol/config.hpp"
#include "vdcbus/rt/allocation_guard.hpp"
#include "vdcbus/support/json_output.hpp"
#include "vdcbus/support/program_log.hpp"

using namespace vdc;

namespace {

constexpr double kDt = 1e-3;           // 1 kHz
constexpr std::size_t kStates = 1000;  // one second: every joint's frequency is a whole number of Hz
constexpr std::size_t kSizes[] = {6, 12, 64};
constexpr int kRepetitions = 5;

// What the programs run: the wire profile decides whether B carries the analytic
// accelerations (full32) or the master and the modules re-create signals (compact16).
struct Variant {
    proto::Profile profile;
    bool adaptation;
    bool full32() const { return profile == proto::Profile::full32; }
    // The profile's name (protocol/config.hpp), "_adaptive" with adaptation on.
    std::string name() const { return std::string(proto::to_string(profile)) + (adaptation ? "_adaptive" : ""); }
};
constexpr Variant kVariants[] = {
    {proto::Profile::full32, false},
    {proto::Profile::full32, true},
    {proto::Profile::compact16, false},
    {proto::Profile::compact16, true},
};

// The chain and the state sequence both solvers see.
struct Scenario {
    std::size_t n = 0;
    test::RandomChain chain;
    std::vector<std::vector<double>> q, qd, qdd;           // [state][joint]
    std::vector<std::vector<JointSetpoint>> desired;       // = the state: zero tracking error
};

std::shared_ptr<const Scenario> make_scenario(std::size_t n) {
    auto s = std::make_shared<Scenario>();
    s->n = n;
    test::RobotGenerator gen(static_cast<unsigned>(4200 + n));
    s->chain = gen.chain(n);
    std::vector<double> centre(n), amp(n), omega(n), phase(n);
    for (std::size_t k = 0; k < n; ++k) {
        centre[k] = gen.uniform(-1.0, 1.0);
        amp[k] = gen.uniform(0.3, 1.2);
        omega[k] = 2.0 * std::numbers::pi * static_cast<double>(1 + k % 3);
        phase[k] = gen.uniform(0.0, 2.0 * std::numbers::pi);
    }
    s->q.assign(kStates, std::vector<double>(n));
    s->qd = s->qdd = s->q;
    s->desired.assign(kStates, std::vector<JointSetpoint>(n));
    for (std::size_t i = 0; i < kStates; ++i) {
        const double t = static_cast<double>(i) * kDt;
        for (std::size_t k = 0; k < n; ++k) {
            const double a = omega[k] * t + phase[k];
            s->q[i][k] = centre[k] + amp[k] * std::sin(a);
            s->qd[i][k] = amp[k] * omega[k] * std::cos(a);
            s->qdd[i][k] = -amp[k] * omega[k] * omega[k] * std::sin(a);
            s->desired[i][k] = {s->q[i][k], s->qd[i][k], s->qdd[i][k]};
        }
    }
    return s;
}

ControlGains gains_for(const Variant& v) {
    ControlGains g;  // the defaults; adaptation as robots/demo6-adaptive.yaml
    if (v.adaptation) {
        g.adaptation = true;
        g.link_update_gain = 0.5;
        g.joint_update_gain = 5.0;
        g.bound_fraction = 0.6;
    }
    return g;
}

// The master's and the modules' state, as vdc-master (MasterRuntime) and each vdc-moduled
// (ModuleNode) hold it: built once, reused every cycle.
struct VdcArm {
    bool full32 = true;
    ChainModel chain;
    ChainData chain_data;
    std::vector<FilteredDerivative> master_qd_filter;  // compact16: q̇ re-created from q
    std::vector<double> master_qd;
    std::vector<CommB> b;
    std::vector<CommC> c;
    std::vector<CommD> d;
    // Per module (one daemon each).
    std::vector<ModuleModel> models;
    std::vector<ModuleData> data;
    std::vector<FilteredDerivative> module_qd_filter;
    std::vector<double> tau;
};

VdcArm make_vdc_arm(const Scenario& s, const Variant& v) {
    VdcArm a;
    a.full32 = v.full32();
    const ControlGains g = gains_for(v);
    std::vector<ModuleKinematics> kin;
    for (const ModuleDescriptor& m : s.chain.modules) {
        kin.push_back(kinematics_of(m));  // the master sees kinematics only
        a.models.push_back(make_module_model(m, g));
        a.data.push_back(make_module_data(a.models.back(), kDt));
    }
    a.chain = make_chain_model(kin, s.chain.gravity, s.chain.base_mount, g.lambda);
    a.chain_data = make_chain_data(a.chain);
    a.master_qd_filter.assign(s.n, FilteredDerivative(400.0, kDt));  // vdc-master's default corner
    a.module_qd_filter.assign(s.n, FilteredDerivative(100.0, kDt));
    a.master_qd.assign(s.n, 0.0);
    a.b.resize(s.n);
    a.c.resize(s.n);
    a.d.resize(s.n);
    a.tau.assign(s.n, 0.0);
    return a;
}

// One period's computation; state i of the sequence.
void vdc_cycle(VdcArm& a, const Scenario& s, std::size_t i) {
    const std::size_t n = s.n;
    const std::vector<double>& q = s.q[i];
    const std::vector<double>& qd = s.qd[i];
    // A: each module feeds its velocity filter with q_k (module_node.cpp, every period) and
    // reports q_k (and its measured q̇_k in full32); compact16: the master re-creates q̇.
    for (std::size_t k = 0; k < n; ++k) benchmark::DoNotOptimize(a.module_qd_filter[k].update(q[k]));
    std::span<const double> qd_master(qd);
    if (!a.full32) {
        for (std::size_t k = 0; k < n; ++k) a.master_qd[k] = a.master_qd_filter[k].update(q[k]);
        qd_master = a.master_qd;
    }
    required_velocities(a.chain, a.chain_data, q, qd_master, s.desired[i], a.full32, a.b);  // Step 2
    for (std::size_t k = 0; k < n; ++k)                                                      // Step 4
        a.c[k] = required_net_force(a.models[k], a.data[k], q[k], qd[k], a.b[k], kDt);
    projection_torques(a.chain, a.chain_data, a.c, a.d);  // Step 6
    for (std::size_t k = 0; k < n; ++k)                   // Step 8
        a.tau[k] = joint_control_torque(a.models[k], a.data[k], a.d[k], kDt);
}

struct KdlArm {
    KDL::Chain chain;
    std::unique_ptr<KDL::ChainIdSolver_RNE> solver;
    std::vector<KDL::JntArray> q, qd, qdd;
    KDL::Wrenches f_ext;
    KDL::JntArray tau;
};

std::unique_ptr<KdlArm> make_kdl_arm(const Scenario& s) {
    auto k = std::make_unique<KdlArm>();
    k->chain = test::kdl_chain(s.chain.modules, s.chain.base_mount);
    const Vec3& g = s.chain.gravity;
    k->solver = std::make_unique<KDL::ChainIdSolver_RNE>(k->chain, KDL::Vector(g.x(), g.y(), g.z()));
    const unsigned nj = k->chain.getNrOfJoints();
    for (std::size_t i = 0; i < kStates; ++i) {
        KDL::JntArray q(nj), qd(nj), qdd(nj);
        for (unsigned j = 0; j < nj; ++j) {
            q(j) = s.q[i][j];
            qd(j) = s.qd[i][j];
            qdd(j) = s.qdd[i][j];
        }
        k->q.push_back(q);
        k->qd.push_back(qd);
        k->qdd.push_back(qdd);
    }
    k->f_ext.assign(k->chain.getNrOfSegments(), KDL::Wrench::Zero());
    k->tau = KDL::JntArray(nj);
    return k;
}

int kdl_cycle(KdlArm& k, std::size_t i) { return k.solver->CartToJnt(k.q[i], k.qd[i], k.qdd[i], k.f_ext, k.tau); }

// Checks before timing: the full32 law equals KDL + drive terms on the first states, and no
// variant allocates per cycle. Returns false (and says why) on a failure.
struct Checks {
    double max_rel_error = 0.0;
    std::map<std::string, std::uint64_t> allocations;  // per cycle, after a warm-up cycle
};
bool check(const Scenario& s, Checks& out) {
    VdcArm a = make_vdc_arm(s, kVariants[0]);
    auto k = make_kdl_arm(s);
    for (std::size_t i = 0; i < 10; ++i) {
        vdc_cycle(a, s, i);
        if (kdl_cycle(*k, i) < 0) return spdlog::error("KDL failed"), false;
        for (std::size_t j = 0; j < s.n; ++j) {
            const Drive& d = s.chain.modules[j].drive;
            const double qd = s.qd[i][j], qdd = s.qdd[i][j];
            const double want = k->tau(static_cast<unsigned>(j)) + d.rotor_inertia * qdd +
                                d.coulomb * static_cast<double>((qd > 0) - (qd < 0)) + d.viscous * qd + d.offset;
            out.max_rel_error = std::max(out.max_rel_error, std::abs(a.tau[j] - want) / (1.0 + std::abs(want)));
        }
    }
    if (!(out.max_rel_error <= 1e-9)) {
        spdlog::error("n={}: vdc differs from KDL by {:.3g} (relative)", s.n, out.max_rel_error);
        return false;
    }
    bool ok = true;
    for (const Variant& v : kVariants) {
        VdcArm arm = make_vdc_arm(s, v);
        vdc_cycle(arm, s, 0);
        std::uint64_t allocations = 0;
        {
            const rt::AllocationGuard guard;
            for (std::size_t i = 1; i < 100; ++i) vdc_cycle(arm, s, i);
            allocations = guard.allocations();
        }
        out.allocations["vdc_" + v.name()] = allocations / 99;
        if (allocations != 0) {
            spdlog::error("n={} {} allocates {} times in 99 cycles", s.n, v.name(), allocations);
            ok = false;
        }
    }
    (void)kdl_cycle(*k, 0);
    std::uint64_t allocations = 0;
    {
        const rt::AllocationGuard guard;
        for (std::size_t i = 1; i < 100; ++i) (void)kdl_cycle(*k, i);
        allocations = guard.allocations();
    }
    out.allocations["kdl_rne"] = allocations / 99;
    return ok;
}

std::string vdc_name(const Variant& v, std::size_t n) { return "vdc_" + v.name() + "/n:" + std::to_string(n); }
std::string kdl_name(std::size_t n) { return "kdl_rne/n:" + std::to_string(n); }

void register_benchmarks() {
    for (std::size_t n : kSizes) {
        const auto s = make_scenario(n);
        auto common = [](benchmark::internal::Benchmark* b) {
            b->Repetitions(kRepetitions)
                ->DisplayAggregatesOnly(true)
                ->ComputeStatistics("min", [](const std::vector<double>& v) { return *std::min_element(v.begin(), v.end()); })
                ->MinTime(0.1)
                ->Unit(benchmark::kMicrosecond);
        };
        common(benchmark::RegisterBenchmark(kdl_name(n).c_str(), [s](benchmark::State& st) {
            auto k = make_kdl_arm(*s);
            std::size_t i = 0;
            for (auto _ : st) {
                benchmark::DoNotOptimize(kdl_cycle(*k, i));
                benchmark::DoNotOptimize(k->tau.data.data());
                benchmark::ClobberMemory();
                if (++i == kStates) i = 0;
            }
            st.counters["modules"] = static_cast<double>(s->n);
        }));
        for (const Variant& v : kVariants) {
            common(benchmark::RegisterBenchmark(vdc_name(v, n).c_str(), [s, v](benchmark::State& st) {
                VdcArm a = make_vdc_arm(*s, v);
                std::size_t i = 0;
                for (auto _ : st) {
                    vdc_cycle(a, *s, i);
                    benchmark::DoNotOptimize(a.tau.data());
                    benchmark::ClobberMemory();
                    if (++i == kStates) i = 0;
                }
                st.counters["modules"] = static_cast<double>(s->n);
            }));
        }
    }
}

// The display reporter, keeping every benchmark's per-cycle CPU time (median and min over
// the repetitions; the single run when --benchmark_repetitions=1).
class Collector : public benchmark::ConsoleReporter {
public:
    struct Times {
        double median = 0.0, min = 0.0;  // µs per cycle
        bool have = false;
    };
    void ReportRuns(const std::vector<Run>& runs) override {
        for (const Run& r : runs) {
            if (r.error_occurred) continue;
            Times& t = times_[r.run_name.function_name];
            const double us = r.GetAdjustedCPUTime();  // in the benchmark's unit: µs
            if (r.run_type == Run::RT_Iteration && r.repetitions <= 1) {
                t.median = t.min = us;
                t.have = true;
            } else if (r.run_type == Run::RT_Aggregate && r.aggregate_name == "median") {
                t.median = us;
                t.have = true;
            } else if (r.run_type == Run::RT_Aggregate && r.aggregate_name == "min") {
                t.min = us;
            }
        }
        ConsoleReporter::ReportRuns(runs);
    }
    const Times* find(const std::string& name) const {
        auto it = times_.find(name);
        return it == times_.end() || !it->second.have ? nullptr : &it->second;
    }

private:
    std::map<std::string, Times> times_;
};

}  // namespace

int main(int argc, char** argv) {
    // Own options: --json FILE|- (the ratios as JSON), taken out before Google Benchmark's.
    std::string json_path;
    std::vector<char*> args;
    // Default: repetitions of all benchmarks interleaved at random, so machine load that
    // comes and goes hits vdc and kdl alike (a later --benchmark_... flag overrides it).
    static char interleave[] = "--benchmark_enable_random_interleaving=true";
    args.push_back(argv[0]);
    args.push_back(interleave);
    for (int i = 1; i < argc; ++i) {
        if (std::strcmp(argv[i], "--json") == 0 && i + 1 < argc) {
            json_path = argv[++i];
        } else if (std::strncmp(argv[i], "--json=", 7) == 0) {
            json_path = argv[i] + 7;
        } else if (std::strcmp(argv[i], "--help") == 0 || std::strcmp(argv[i], "-h") == 0) {
            std::printf(
                "bench_control_cycle: one VDC cycle's computation (master Steps 2, 6 + every module's Steps 4, 8)\n"
                "against KDL ChainIdSolver_RNE::CartToJnt, n = 6, 12, 64 modules; prints vdc/kdl per n.\n"
                "  --json FILE|-   also write the ratios as JSON (- = stdout)\n"
                "  plus Google Benchmark's options (--benchmark_filter, --benchmark_repetitions,\n"
                "  --benchmark_out FILE, --benchmark_out_format json, ...)\n");
            return 0;
        } else {
            args.push_back(argv[i]);
        }
    }
    int nargs = static_cast<int>(args.size());
    benchmark::Initialize(&nargs, args.data());
    if (benchmark::ReportUnrecognizedArguments(nargs, args.data())) return 2;

    vdc::support::make_program_logger("bench_control_cycle");
    nlohmann::ordered_json checks = nlohmann::ordered_json::object();
    for (std::size_t n : kSizes) {
        Checks c;
        if (!check(*make_scenario(n), c)) return 1;
        checks[std::to_string(n)] = {{"max_rel_error_vs_kdl", c.max_rel_error}, {"allocations_per_cycle", c.allocations}};
    }
    register_benchmarks();
    Collector collector;
    benchmark::RunSpecifiedBenchmarks(&collector);
    benchmark::Shutdown();

    // Summary: CPU time per cycle, median over the repetitions, ratio vdc / kdl (target ≤ 1).
    nlohmann::ordered_json out = {{"benchmark", "control_cycle"},
                          {"time", "cpu_us_per_cycle"},
                          {"statistic", "median of repetitions"},
                          {"target_ratio", 1.0},
                          {"checks", checks},
                          {"sizes", nlohmann::ordered_json::array()}};
    std::printf("\ncontrol cycle vs KDL ChainIdSolver_RNE: CPU time per cycle (median of repetitions), "
                "ratio = vdc / kdl (target <= 1.0)\n%4s %12s", "n", "kdl_rne_us");
    for (const Variant& v : kVariants) std::printf(" %26s", v.name().c_str());
    std::printf("\n");
    bool all_within = true, any = false;
    for (std::size_t n : kSizes) {
        const Collector::Times* k = collector.find(kdl_name(n));
        if (k == nullptr) continue;
        nlohmann::ordered_json row = {{"n", n}, {"kdl_rne_us", k->median}, {"kdl_rne_min_us", k->min}};
        std::printf("%4zu %12.3f", n, k->median);
        for (const Variant& v : kVariants) {
            const Collector::Times* t = collector.find(vdc_name(v, n));
            if (t == nullptr) {
                std::printf(" %26s", "-");
                continue;
            }
            any = true;
            const double ratio = t->median / k->median;
            const double ratio_min = k->min > 0 ? t->min / k->min : 0.0;
            all_within = all_within && ratio <= 1.0;
            row[v.name()] = {{"us", t->median}, {"min_us", t->min}, {"ratio", ratio}, {"ratio_of_min", ratio_min}};
            char cell[64];
            std::snprintf(cell, sizeof cell, "%.3fx (%.3f us)", ratio, t->median);
            std::printf(" %26s", cell);
        }
        std::printf("\n");
        out["sizes"].push_back(row);
    }
    if (any) std::printf("ratio <= 1.0 for every n and variant: %s\n", all_within ? "yes" : "no");
    if (!json_path.empty()) {
        try {
            vdc::support::write_json(out, json_path);
        } catch (const std::exception& e) {
            spdlog::error("{}", e.what());
            return 1;
        }
    }
    return 0;
}
