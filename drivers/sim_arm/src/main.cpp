// vdc-sim-arm: the virtual arm. A MuJoCo model generated from a robot file, served to the
// module daemons' SimulatedJoint clients through POSIX shared memory (docs/sim-arm.md).
#include <pthread.h>
#include <sched.h>
#include <signal.h>

#include <CLI/CLI.hpp>
#include <Eigen/Core>
#include <atomic>
#include <cerrno>
#include <cmath>
#include <functional>
#include <numbers>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <memory>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "vdcbus/drivers/perturbation.hpp"
#include "vdcbus/drivers/plant_effects.hpp"
#include "vdcbus/drivers/shared_segment.hpp"
#include "vdcbus/drivers/sim_arm.hpp"
#include "vdcbus/drivers/sim_report.hpp"
#include "vdcbus/drivers/sim_server.hpp"
#include "vdcbus/robot/robot_file.hpp"
#include "vdcbus/support/command_line.hpp"
#include "vdcbus/support/json_output.hpp"
#include "vdcbus/support/number_field.hpp"
#include "vdcbus/support/program_log.hpp"

namespace {

std::atomic<bool> g_stop{false};
void on_signal(int) { g_stop.store(true); }

// The per-cycle truth log (--log), written while the arm runs: the stepping loop hands each
// row to this thread through a ring (no allocation and no I/O on the loop), so the arm's
// memory stays flat however long the run. The same CSV as write_truth_csv.
class TruthLog {
public:
    TruthLog(const std::string& path, int n) : path_(path), ring_(2048) {  // 2 s of rows at 1 kHz
        vdc::drv::write_truth_csv(path, n, {});  // the header
        file_ = std::fopen(path.c_str(), "a");
        if (!file_) throw std::runtime_error("cannot write " + path + ": " + std::strerror(errno));
        thread_ = std::thread([this] { run(); });
    }
    ~TruthLog() {
        try {
            finish();
        } catch (...) {
        }
    }
    vdc::rt::SpscRing<vdc::drv::TruthRow>& ring() { return ring_; }
    // Writes what is left and closes the file; throws naming the file if writing failed.
    void finish() {
        stop_.store(true);
        if (thread_.joinable()) thread_.join();
        if (!file_) return;
        drain();
        const bool failed = std::ferror(file_) != 0;
        const bool closed = std::fclose(file_) == 0;
        file_ = nullptr;
        if (failed || !closed) throw std::runtime_error("writing " + path_ + " failed: " + std::strerror(errno));
    }

private:
    void run() {
        // Not the arm's SCHED_FIFO (a thread inherits chrt's): the writer must never delay a step.
        sched_param p{};
        pthread_setschedparam(pthread_self(), SCHED_OTHER, &p);
        while (!stop_.load()) {
            if (!drain()) std::this_thread::sleep_for(std::chrono::milliseconds(2));
        }
    }
    bool drain() {
        bool any = false;
        vdc::drv::TruthRow r;
        char buf[32];
        while (ring_.pop(r)) {
            any = true;
            for (std::uint32_t c = 0; c < r.width; ++c) {
                std::snprintf(buf, sizeof buf, "%.17g", r.v[c]);
                if (c) std::fputc(',', file_);
                std::fputs(buf, file_);
            }
            std::fputc('\n', file_);
        }
        return any;
    }

    std::string path_;
    vdc::rt::SpscRing<vdc::drv::TruthRow> ring_;
    std::FILE* file_ = nullptr;
    std::atomic<bool> stop_{false};
    std::thread thread_;
};

nlohmann::ordered_json query_json(const vdc::drv::sim::Segment& s) {
    const auto& h = s.header;
    nlohmann::ordered_json modules = nlohmann::ordered_json::array();
    for (std::uint32_t k = 0; k < h.n_modules; ++k) {
        const auto& sl = s.slots[k];
        vdc::drv::sim::StateSample st;
        vdc::drv::sim::read_state(sl, st);
        modules.push_back({{"index", k},
                           {"position", st.position},
                           {"velocity", st.velocity},
                           {"applied_torque", st.applied_torque},
                           {"commanded_torque", sl.torque.load()},
                           {"enabled", sl.enabled.load()},
                           {"brake", sl.brake.load()},
                           {"faults", sl.faults.load()},
                           {"client_pid", sl.client_pid.load()},
                           {"commands", sl.command_count.load()},
                           {"missed_commands", sl.missed_commands.load()}});
    }
    return {{"cycle", h.cycle.load()},
            {"sim_time_s", h.sim_time.load()},
            {"running", h.running.load()},
            {"sim_pid", h.sim_pid},
            {"period_s", h.period_s},
            {"clock", h.clock == vdc::drv::sim::ClockMode::lockstep ? "lockstep" : "realtime"},
            {"step_seq", h.step_seq.load()},
            {"step_waiters", h.step_waiters.load()},
            {"step_wakes", h.step_wakes.load()},
            {"modules", modules}};
}

}  // namespace

int main(int argc, char** argv) {
    CLI::App app{
        "vdc-sim-arm: the virtual arm. Builds a MuJoCo model from a robot file and serves it to the\n"
        "module daemons (SimulatedJoint) through POSIX shared memory /dev/shm/<--shm>, which works\n"
        "across network namespaces. See docs/sim-arm.md."};
    std::string robot_file, shm = "vdc-sim-arm", clock = "lockstep", integrator = "rk4", log_file, json_file,
                            mjcf_file;
    std::size_t modules = 0;
    double rate = 1000.0, perturb = 0.0, duration = 0.0, timeout_ms = 100.0;
    int substeps = 1;
    std::uint64_t seed = 1;
    std::vector<double> initial_q;
    bool query = false;
    app.add_option("--robot", robot_file, "Robot file (YAML, docs/robot-file.md); required unless --query")
        ->check(CLI::ExistingFile);
    app.add_option("--modules", modules, "Use N copies of the robot file's first module (0 = the file's modules)")
        ->check(CLI::Range(0, 64));
    app.add_option("--shm", shm, "Shared-memory name: the segment is /dev/shm/<NAME>")->capture_default_str();
    app.add_option("--rate", rate, "Control rate in Hz: one simulator cycle = 1/rate s")
        ->check(CLI::Range(1.0, 100000.0))
        ->capture_default_str();
    CLI::Option* substeps_opt = app.add_option("--substeps", substeps, "MuJoCo steps per control period (timestep = 1/(rate*substeps))")
        ->check(CLI::Range(1, 100))
        ->capture_default_str();
    app.add_option("--integrator", integrator, "MuJoCo integrator: rk4 (default: no contacts, smooth, 4th order), "
                                               "euler (semi-implicit), implicit")
        ->check(CLI::IsMember({"rk4", "euler", "implicit"}))
        ->capture_default_str();
    app.add_option("--clock", clock, "lockstep: advance one period when every enabled module's torque for the "
                                     "cycle has arrived (deterministic); realtime: CLOCK_MONOTONIC schedule")
        ->check(CLI::IsMember({"lockstep", "realtime"}))
        ->capture_default_str();
    app.add_option("--perturb", perturb, "True masses, centres of mass, inertias and drive parameters differ from "
                                         "the file by up to this fraction (uniform), in [0, 1)")
        ->check(CLI::Range(0.0, 0.999999))
        ->capture_default_str();
    app.add_option("--seed", seed, "Seed of the perturbation and of the plant's noise (same seed, same truth; each "
                                   "effect draws from its own stream)")
        ->capture_default_str();
    // The plant (docs/sim-arm.md "The plant"): a preset, and every effect as its own option,
    // which overrides the preset's value when given.
    std::string plant_name = "ideal";
    app.add_option("--plant", plant_name, "ideal: exact sensors, the file's friction, rigid joints, an instantaneous "
                                          "drive (as before). realistic: every effect below at its documented default")
        ->check(CLI::IsMember({"ideal", "realistic"}))
        ->capture_default_str();
    vdc::drv::PlantEffects given;
    std::vector<std::function<void(vdc::drv::PlantEffects&)>> overrides;
    // Each effect option writes into `given`; the member pointer copies it over the preset.
    const auto effect = [&](const char* name, auto member, const char* help, auto low, auto high) {
        CLI::Option* o = app.add_option(name, given.*member, help)->check(CLI::Range(low, high))->group("Plant effects");
        overrides.push_back([o, member, &given](vdc::drv::PlantEffects& p) {
            if (o->count() > 0) p.*member = given.*member;
        });
    };
    using PE = vdc::drv::PlantEffects;
    effect("--gear-ratio", &PE::gear_ratio, "Motor revolutions per joint revolution (encoder counts, ripple angle); "
                                             "realistic 100", 1.0, 1e4);
    effect("--encoder-lines", &PE::encoder_lines, "Encoder lines per motor revolution; 0 = exact position "
                                                   "(realistic 2000)", 0, 1'000'000);
    effect("--encoder-edges", &PE::encoder_edges, "Counts per line: 4 = quadrature (default), 2, 1", 1, 4);
    effect("--position-noise", &PE::position_noise, "σ of Gaussian position noise, rad (realistic 5e-6)", 0.0, 0.1);
    effect("--torque-noise", &PE::torque_noise, "σ of Gaussian noise on the reported torque, N·m (realistic 0.05)",
           0.0, 100.0);
    effect("--extra-coulomb", &PE::extra_coulomb, "Coulomb friction beyond the file's, N·m (realistic 0.1)", 0.0,
           1000.0);
    effect("--extra-viscous", &PE::extra_viscous, "Viscous friction beyond the file's, N·m·s/rad (realistic 0.2)",
           0.0, 1000.0);
    effect("--ripple", &PE::ripple, "Torque ripple amplitude, fraction of the delivered torque (realistic 0.02)", 0.0,
           0.5);
    effect("--ripple-cycles", &PE::ripple_cycles, "Ripple cycles per motor revolution (realistic 24)", 0, 1000);
    effect("--joint-stiffness", &PE::joint_stiffness, "Harmonic drive torsional stiffness between motor and link, "
                                                       "N·m/rad; 0 = rigid (realistic 1e4)", 0.0, 1e8);
    effect("--joint-damping", &PE::joint_damping, "Damping of that spring, N·m·s/rad (realistic 2)", 0.0, 1e4);
    double lag_ms = 0.0;
    CLI::Option* lag_opt = app.add_option("--current-lag", lag_ms, "Current-loop time constant, ms: first-order lag "
                                                                   "of the torque (realistic 0.3)")
                               ->check(CLI::Range(0.0, 100.0))
                               ->group("Plant effects");

    app.add_option("--duration", duration, "Simulated seconds to run; 0 = until SIGINT/SIGTERM")
        ->check(CLI::NonNegativeNumber)
        ->capture_default_str();
    app.add_option("--initial-q", initial_q, "Initial joint positions, rad, one per joint (default all 0)")
        ->delimiter(',')
        // CLI11 alone would take "nan" and "inf": the one number reader refuses them.
        ->check(CLI::Validator(
            [](std::string& v) {
                return vdc::support::to_finite_double(v) ? std::string()
                                                         : "'" + v + "' is not " + std::string(vdc::support::kFiniteNumberForm);
            },
            "FINITE"));
    app.add_option("--command-timeout", timeout_ms,
                   "ms: lockstep waits at most this long for an enabled module's torque; realtime treats older "
                   "commands as missing. Either way that module gets zero torque, counted")
        ->check(CLI::PositiveNumber)
        ->capture_default_str();
    app.add_option("--cycle-log", log_file, "Write the per-cycle truth: CSV t,q1..,qd1..,tau1.. (applied)");
    std::string message_log;
    app.add_option("--log", message_log, "Also write the messages to this file (with time stamps)");
    app.add_option("--json", json_file, "Write a JSON summary at exit, with the true (perturbed) parameters");
    app.add_option("--mjcf", mjcf_file, "Also write the generated MuJoCo model (MJCF XML) to this file");
    app.add_flag("--query", query, "Print the running simulator's state (per joint: position, applied torque, "
                                   "enabled, brake, faults, counters) as JSON and exit");
    vdc::support::add_version_flag(app, "vdc-sim-arm");
    if (const auto rc = vdc::support::parse_command_line(app, argc, argv)) return *rc;
    if (!vdc::support::open_program_log("vdc-sim-arm", message_log)) return 2;

    try {
        if (query) {
            auto seg = vdc::drv::sim::SharedSegment::open(shm);
            vdc::support::write_json(query_json(seg.segment()), "-");
            return 0;
        }
        if (robot_file.empty()) {
            spdlog::error("--robot FILE is required (or --query)");
            return 2;
        }
        vdc::RobotDescription nominal = vdc::load_robot_file(robot_file);
        if (modules > 0) nominal = vdc::replicate_module(nominal, modules);
        const vdc::RobotDescription truth = vdc::drv::perturb_robot(nominal, perturb, seed);
        const int n = static_cast<int>(truth.modules.size());
        if (!initial_q.empty() && static_cast<int>(initial_q.size()) != n) {
            spdlog::error("--initial-q has {} values, the arm has {} joints", initial_q.size(), n);
            return 2;
        }
        vdc::drv::PlantEffects plant = plant_name == "realistic" ? vdc::drv::realistic_plant() : vdc::drv::ideal_plant();
        for (const auto& apply : overrides) apply(plant);
        if (lag_opt->count() > 0) plant.current_lag_s = lag_ms * 1e-3;
        plant.seed = seed;
        if (const std::string bad = vdc::drv::check_plant(plant); !bad.empty()) {
            spdlog::error("{}", bad);
            return 2;
        }
        Eigen::VectorXd q0 = Eigen::VectorXd::Zero(n);
        for (int k = 0; k < static_cast<int>(initial_q.size()); ++k) q0[k] = initial_q[static_cast<std::size_t>(k)];

        vdc::drv::SimArmOptions ao;
        ao.control_period_s = 1.0 / rate;
        ao.substeps = substeps;
        ao.integrator = integrator == "euler"      ? vdc::drv::Integrator::euler
                        : integrator == "implicit" ? vdc::drv::Integrator::implicit
                                                   : vdc::drv::Integrator::rk4;
        ao.plant = plant;
        if (plant.elastic()) {
            // The substep must resolve the highest motor-link resonance: ω h ≤ 0.25 keeps the
            // frequency error of the coupling below 0.3 % ((ω h)² / 24). Without --substeps the
            // arm takes as many as that needs; given ones beyond ω h = 1 are refused.
            vdc::drv::SimArm probe(truth, ao);
            probe.set_state(q0, Eigen::VectorXd::Zero(n));
            const double wh1 = probe.elastic_frequency_bound() * ao.control_period_s;
            const int needed = std::max(1, static_cast<int>(std::ceil(wh1 / vdc::drv::kElasticSubstepOmegaH)));
            if (substeps_opt->count() == 0) {
                if (needed > 100) {
                    spdlog::error("--joint-stiffness {:g}: the resonance at up to {:.0f} Hz needs {} substeps at "
                                  "--rate {:g}, more than 100; lower the stiffness or raise the rate",
                                  plant.joint_stiffness, wh1 / ao.control_period_s / (2.0 * std::numbers::pi), needed, rate);
                    return 2;
                }
                substeps = std::max(substeps, needed);
            } else if (wh1 / substeps > 1.0) {
                spdlog::error("--substeps {}: the elastic joints' resonance at up to {:.0f} Hz needs at least {} "
                              "(ω h ≤ 1; {} for ω h ≤ {:g}) at --rate {:g}",
                              substeps, wh1 / ao.control_period_s / (2.0 * std::numbers::pi), static_cast<int>(std::ceil(wh1)),
                              needed, vdc::drv::kElasticSubstepOmegaH, rate);
                return 2;
            }
            ao.substeps = substeps;
        }
        vdc::drv::SimArm arm(truth, ao);
        if (!mjcf_file.empty()) vdc::drv::write_text_file(mjcf_file, arm.mjcf());
        arm.set_state(q0, Eigen::VectorXd::Zero(n));

        const auto mode = clock == "realtime" ? vdc::drv::sim::ClockMode::realtime : vdc::drv::sim::ClockMode::lockstep;
        auto seg = vdc::drv::sim::SharedSegment::create(shm, static_cast<std::uint32_t>(n), ao.control_period_s, mode);

        struct sigaction sa {};
        sa.sa_handler = on_signal;
        sigemptyset(&sa.sa_mask);
        sigaction(SIGINT, &sa, nullptr);
        sigaction(SIGTERM, &sa, nullptr);

        vdc::drv::SimServerOptions so;
        so.clock = mode;
        so.period_s = ao.control_period_s;
        so.command_timeout_s = timeout_ms * 1e-3;
        so.duration_s = duration;
        std::unique_ptr<TruthLog> truth_log;
        if (!log_file.empty()) {
            truth_log = std::make_unique<TruthLog>(log_file, n);
            so.truth = &truth_log->ring();
        }
        vdc::drv::SimServer server(arm, seg, truth, so);
        spdlog::info("{} joints, {} clock at {:g} Hz ({} substeps, {}), shm /dev/shm/{}, plant {}", n, clock, rate,
                     substeps, vdc::drv::integrator_name(ao.integrator),
                     vdc::drv::sim::SharedSegment::normalized(shm).substr(1), plant_name);
        const vdc::drv::SimRunSummary sum = server.run(g_stop);
        spdlog::info("stopped after {} cycles ({:.3f} s simulated, {:.3f} s wall)", sum.cycles, sum.sim_time_s,
                     sum.wall_time_s);
        if (truth_log) truth_log->finish();
        if (sum.rt_allocations > 0)
            spdlog::warn("the stepping loop made {} heap allocations, the first in cycle {}", sum.rt_allocations,
                         sum.rt_first_allocation_cycle);
        if (!json_file.empty()) {
            vdc::drv::SimRunInfo info{robot_file, clock, vdc::drv::integrator_name(ao.integrator), rate, substeps,
                                      arm.timestep(), perturb, seed, shm};
            nlohmann::ordered_json j = vdc::drv::summary_json(info, truth, sum);
            j["plant"] = vdc::drv::plant_json(plant_name, plant);
            j["rt_allocations"] = sum.rt_allocations;
            j["rt_first_allocation"] =
                sum.rt_first_allocation_after_ns < 0
                    ? nlohmann::ordered_json()
                    : nlohmann::ordered_json{{"cycle", sum.rt_first_allocation_cycle},
                                             {"after_start_s", 1e-9 * static_cast<double>(sum.rt_first_allocation_after_ns)}};
            j["truth_rows_dropped"] = sum.truth_rows_dropped;
            vdc::support::write_json(j, json_file);
        }
        return 0;  // seg's destructor unlinks /dev/shm/<shm>
    } catch (const std::exception& e) {
        spdlog::error("{}", e.what());
        return 1;
    }
}
