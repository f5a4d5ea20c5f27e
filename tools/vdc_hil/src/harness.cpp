#include "harness.hpp"

#include <signal.h>
#include <stdlib.h>
#include <time.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <stdexcept>
#include <thread>

#include "cyclictest.hpp"
#include "debris.hpp"
#include "drives.hpp"
#include "floor.hpp"
#include "impair.hpp"
#include "naming.hpp"
#include "plot.hpp"
#include "process.hpp"
#include "recovery.hpp"
#include "rogue.hpp"
#include "soak.hpp"
#include "summary.hpp"
#include "topology.hpp"
#include "vdcbus/protocol/budget.hpp"
#include "vdcbus/drivers/shared_segment.hpp"
#include "vdcbus/robot/key_file.hpp"
#include "vdcbus/robot/robot_file.hpp"
#include "vdcbus/rt/clock.hpp"
#include "vdcbus/support/json_output.hpp"

#include <spdlog/spdlog.h>

namespace vdc::hil {
namespace fs = std::filesystem;
using nlohmann::json;

std::string default_base_robot() { return std::string(VDCBUS_SOURCE_DIR) + "/robots/demo6.yaml"; }

namespace {

// The project's one clock (CLOCK_MONOTONIC): the simulator's last_command_ns / disabled_ns
// stamps and the master's event t_ns are read from it too.
std::int64_t mono_ns() { return rt::now_ns(); }

std::string fmt(double v) {
    std::ostringstream s;
    s.precision(17);
    s << v;
    return s.str();
}

struct BadInput : std::runtime_error {
    using std::runtime_error::runtime_error;
};

json status_json(const std::optional<ExitStatus>& s) {
    if (!s) return nullptr;
    if (s->exited) return json{{"exit_code", s->code}};
    return json{{"signal", s->signal}};
}

class Run {
public:
    Run(const HilOptions& o, const std::atomic<int>& stop) : o_(o), stop_(stop), self_(::getpid()) {}
    ~Run() { cleanup_workdir(); }

    int execute();

private:
    void prepare();
    void measure_bus_floor(const RobotDescription& robot);
    void start_processes();
    void start_drives();
    void wait_for_drive_joints();
    void supervise();
    void stop_processes();
    json collect();
    void teardown(json& report);
    void log(const std::string& s) const {
        if (!o_.quiet) spdlog::info("{}", s);
    }
    std::string bin(const std::string& name) const { return (fs::path(o_.bin_dir) / name).string(); }
    std::string work(const std::string& name) const { return (fs::path(work_) / name).string(); }
    void fail(const std::string& why) {
        if (failure_.empty()) failure_ = why;
        log("FAILURE: " + why);
    }
    void cleanup_workdir() {
        if (!work_.empty() && temp_work_) {
            std::error_code ec;
            fs::remove_all(work_, ec);
            work_.clear();
        }
    }
    std::string module_name(int k) const { return names_[static_cast<std::size_t>(k - 1)]; }
    std::vector<std::string> master_command(double duration_s, const std::string& json, const std::string& csv) const;
    std::vector<std::string> daemon_common(const std::string& robot) const;
    std::unique_ptr<Child> per_module_daemon(int k, const std::string& robot, const std::string& serial,
                                             const std::string& tag) const;
    void inject_faults(double t);
    void watch_recovery(std::int64_t now);
    bool swapped_out(std::size_t daemon_index) const;
    json recovery_records(const json& master_report);

    const HilOptions& o_;
    const std::atomic<int>& stop_;
    pid_t self_;
    std::string work_;
    bool temp_work_ = false;
    std::string robot_path_;
    int n_ = 0;
    RobotDescription robot_;
    std::vector<std::string> names_;
    std::unique_ptr<Topology> topo_;  // --bus eth
    std::string can_link_;            // --bus can: the arm's vcan, once created
    std::string key_path_;            // --auth required: the run's bus key file
    // The bus option of vdc-master and vdc-moduled, and where they run (a namespace on Ethernet).
    // --can-bitrate ARB/DATA is a CAN FD bus, RATE alone a classic one (vdc-budget's canfd:/can:).
    bool can_fd() const { return o_.can_bitrate.find('/') != std::string::npos; }
    std::string bus_arg() const {
        return o_.bus == "can" ? "can:" + arm_can_link(self_) : std::string("eth:") + bus_interface;
    }
    std::vector<std::string> master_side(std::vector<std::string> argv) const {
        return topo_ ? in_namespace(topo_->master_ns(), std::move(argv)) : argv;
    }
    std::vector<std::string> module_side(int k, std::vector<std::string> argv) const {
        return topo_ ? in_namespace(topo_->module_ns(k), std::move(argv)) : argv;
    }
    std::unique_ptr<Drives> drives_;  // --drives cia402
    std::unique_ptr<RogueStation> rogue_;  // --rogue
    std::vector<LinkImpairment> impair_plan_;  // --impair, one per link
    std::unique_ptr<Impairments> impair_;
    std::unique_ptr<Child> sim_, master_;
    std::vector<std::unique_ptr<Child>> awake_;  // --keep-cpus-awake busy loops
    std::optional<FloorResult> floor_;
    std::string floor_error_;
    std::unique_ptr<Cyclictest> cyclictest_;
    std::optional<CyclictestResult> cyclictest_result_;
    std::string cyclictest_error_;
    std::vector<std::unique_ptr<Child>> daemons_;
    std::optional<drv::sim::SharedSegment> seg_;
    std::string failure_;
    std::vector<std::string> drive_problems_;
    int interrupted_ = 0;
    // Fault injection bookkeeping (times in s after the arm was first enabled).
    std::optional<std::int64_t> enabled_ns_;
    std::vector<std::optional<double>> daemon_killed_at_;
    std::optional<double> master_killed_at_;
    std::int64_t master_kill_ns_ = 0;
    std::vector<std::optional<double>> zero_after_kill_s_;
    std::vector<std::optional<double>> zero_after_last_command_s_;
    std::vector<std::string> removed_debris_;
    // Hot swaps (--swap-module), one entry per swap, in the order given.
    struct SwapState {
        std::optional<std::int64_t> killed_ns, spare_ns, braked_ns;
        std::string serial_before, serial_after;
    };
    std::vector<SwapState> swaps_;
    std::vector<std::optional<StallTiming>> stall_timing_;  // one per o_.stalls, once done
    std::vector<std::string> serials_;  // each module's serial now (module name, then <old>-r1, ...)
    struct SwappedDaemon {
        int module = 0;
        std::unique_ptr<Child> child;
    };
    std::vector<SwappedDaemon> swapped_daemons_;  // per-module daemons killed by a swap
    std::string spare_robot_path_;
    // --restart-master-at: the first master, and what vdc-hil saw of the restart.
    std::unique_ptr<Child> first_master_;
    std::optional<std::int64_t> restart_killed_ns_, restart_started_ns_, restart_running_ns_;
    std::vector<bool> disabled_since_restart_;
    std::vector<int> daemon_pids_at_restart_;
    std::string master_json_ = "master.json", master_csv_ = "master.csv";
    std::chrono::steady_clock::time_point deadline_;
    std::unique_ptr<SoakSampler> soak_;
    void start_soak(std::int64_t now);
};

// The soak sampler starts with the arm's enable: every process vdc-hil started that runs now.
void Run::start_soak(std::int64_t now) {
    const double every = o_.sample_every_s > 0 ? o_.sample_every_s : o_.duration_s > 600.0 ? 60.0 : 1.0;
    soak_ = std::make_unique<SoakSampler>(every, o_.rate_hz);
    if (sim_) soak_->add_process("sim", sim_->name(), sim_->pid());
    for (std::size_t i = 0; i < daemons_.size(); ++i)
        soak_->add_process(o_.daemons == "shared" ? "module-host" : "daemon", daemons_[i]->name(), daemons_[i]->pid(),
                           o_.daemons == "shared" ? 0 : static_cast<int>(i + 1));
    if (master_) soak_->add_process("master", master_->name(), master_->pid());
    soak_->set_master_log(work(master_csv_));
    soak_->start(now);
}

void Run::prepare() {
    if (o_.robot_file.empty() == (o_.modules == 0)) throw BadInput("give exactly one of --robot FILE and --modules N");
    for (const char* b : {"vdc-sim-arm", "vdc-moduled", "vdc-master"})
        if (::access(bin(b).c_str(), X_OK) != 0)
            throw BadInput("--bin-dir " + o_.bin_dir + ": no executable " + b + " (build it first)");
    if (::geteuid() != 0) throw BadInput("vdc-hil needs root (network namespaces, veth, bridge)");
    if (o_.drives != "sim" && o_.drives != "cia402") throw BadInput("--drives " + o_.drives + ": allowed: sim, cia402");
    if (o_.drives == "cia402") {
        if (::access(bin("vdc-drive-sim").c_str(), X_OK) != 0)
            throw BadInput("--bin-dir " + o_.bin_dir + ": no executable vdc-drive-sim (build it first)");
        // The vcans live in the root namespace, where the shared host opens its joints.
        if (o_.daemons != "shared") throw BadInput("--drives cia402 needs --daemons shared");
    }

    RobotDescription robot;
    try {
        robot = load_robot_file(o_.robot_file.empty() ? o_.base_robot : o_.robot_file);
        if (o_.modules > 0) robot = replicate_module(robot, o_.modules);
    } catch (const std::exception& e) {
        throw BadInput(e.what());
    }
    n_ = static_cast<int>(robot.modules.size());
    robot_ = robot;
    if (n_ > 64) throw BadInput("the robot has " + std::to_string(n_) + " modules; vdc-hil supports 1..64");
    for (const auto& m : robot.modules) names_.push_back(m.name);
    for (const auto& k : o_.kill_modules)
        if (k.module < 1 || k.module > n_)
            throw BadInput("--kill-module: module " + std::to_string(k.module) + " is not in 1.." + std::to_string(n_));
    if (o_.daemons != "shared" && o_.daemons != "per-module")
        throw BadInput("--daemons " + o_.daemons + ": allowed: shared, per-module");
    for (const auto& st : o_.stalls) {
        if (st.module > n_)
            throw BadInput("--stall-module: module " + std::to_string(st.module) + " is not in 1.." + std::to_string(n_));
        if (st.at_s >= o_.duration_s)
            throw BadInput(std::string(st.module ? "--stall-module" : "--stall-master") + ": T " + fmt(st.at_s) +
                           " is not in [0, " + fmt(o_.duration_s) + ") (--duration)");
    }
    for (const auto& w : o_.swap_modules) {
        if (w.module < 1 || w.module > n_)
            throw BadInput("--swap-module: module " + std::to_string(w.module) + " is not in 1.." + std::to_string(n_));
        if (w.at_s >= o_.duration_s)
            throw BadInput("--swap-module " + std::to_string(w.module) + "@" + fmt(w.at_s) + ": T is not in [0, " +
                           fmt(o_.duration_s) + ") (--duration)");
    }
    if (!o_.spare_robot.empty()) {
        if (o_.swap_modules.empty()) throw BadInput("--spare-robot " + o_.spare_robot + " needs --swap-module");
        RobotDescription spare;
        try {
            spare = load_robot_file(o_.spare_robot);
        } catch (const std::exception& e) {
            throw BadInput("--spare-robot: " + std::string(e.what()));
        }
        for (const auto& w : o_.swap_modules)
            if (static_cast<std::size_t>(w.module) > spare.modules.size())
                throw BadInput("--spare-robot " + o_.spare_robot + " has " + std::to_string(spare.modules.size()) +
                               " modules: no module " + std::to_string(w.module) + " for --swap-module " +
                               std::to_string(w.module) + "@" + fmt(w.at_s));
        spare_robot_path_ = fs::absolute(o_.spare_robot).string();
    }
    if (o_.restart_master_at_s) {
        if (o_.kill_master_at_s) throw BadInput("give at most one of --kill-master-at and --restart-master-at");
        // The new master runs the rest of --duration; vdc-master needs some of it to start.
        if (*o_.restart_master_at_s < 0.0 || *o_.restart_master_at_s > o_.duration_s - 0.1)
            throw BadInput("--restart-master-at " + fmt(*o_.restart_master_at_s) + ": T is not in [0, " +
                           fmt(o_.duration_s - 0.1) + "] (--duration - 0.1 s, the new master's shortest run)");
    }
    if (!o_.on_loss.empty() && o_.on_loss != "hold" && o_.on_loss != "stop")
        throw BadInput("--on-loss " + o_.on_loss + ": allowed: hold, stop");
    if (o_.bus != "eth" && o_.bus != "can") throw BadInput("--bus " + o_.bus + ": allowed: eth, can");
    if (!o_.rogue.empty()) {
        if (o_.bus != "eth") throw BadInput("--rogue needs --bus eth (the rogue is a station on the bridge)");
        if (::access(bin("vdc-rogue").c_str(), X_OK) != 0)
            throw BadInput("--bin-dir " + o_.bin_dir + ": no executable vdc-rogue (build it first)");
    }
    if (!o_.impair.empty()) {
        if (o_.bus != "eth") throw BadInput("--impair needs --bus eth (the forwarder sits on a station's veth)");
        try {
            impair_plan_ = plan_impairments(o_.impair, n_);
        } catch (const std::exception& e) {
            throw BadInput(e.what());
        }
        if (::access(bin("vdc-impair").c_str(), X_OK) != 0)
            throw BadInput("--bin-dir " + o_.bin_dir + ": no executable vdc-impair (build it first)");
    }
    if (o_.auth != "off" && o_.auth != "required") throw BadInput("--auth " + o_.auth + ": allowed: off, required");
    if (o_.bus == "can" && !proto::parse_bus((can_fd() ? "canfd:" : "can:") + o_.can_bitrate).ok())
        throw BadInput("--can-bitrate " + o_.can_bitrate +
                       ": allowed ARB/DATA for CAN FD (ARB <= 1M, ARB <= DATA <= 12M, e.g. 1M/5M) or RATE for "
                       "classic CAN (<= 1M, e.g. 500k)");

    removed_debris_ = remove_stale_debris();
    for (const auto& r : removed_debris_) log("removed stale debris of an earlier run: " + r);
    if (o_.drives == "cia402" || o_.bus == "can") {
        try {
            check_vcan_available(self_, o_.bus == "can" ? "--bus can" : "--drives cia402");
        } catch (const std::exception& e) {
            throw BadInput(e.what());
        }
    }
    try {
        check_bridge_free(o_.bridge);
    } catch (const std::exception& e) {
        throw BadInput(e.what());
    }

    if (!o_.keep_logs.empty()) {
        fs::create_directories(o_.keep_logs);
        work_ = fs::absolute(o_.keep_logs).string();
    } else {
        std::string tmpl = (fs::temp_directory_path() / "vdc-hil.XXXXXX").string();
        if (!::mkdtemp(tmpl.data())) throw std::runtime_error("mkdtemp " + tmpl + " failed");
        work_ = tmpl;
        temp_work_ = true;
    }
    if (o_.modules > 0) {
        robot_path_ = work("robot.yaml");
        std::ofstream f(robot_path_);
        f << "# written by vdc-hil: " << o_.modules << " copies of the first module of " << o_.base_robot << "\n"
          << robot_to_yaml(robot);
        if (!f) throw std::runtime_error("cannot write " + robot_path_);
    } else {
        robot_path_ = fs::absolute(o_.robot_file).string();
    }
    if (o_.auth == "required") {
        key_path_ = work("bus.key");
        // A --keep-logs directory used again holds an earlier run's key: this run makes its own.
        std::error_code ec;
        fs::remove(key_path_, ec);
        write_new_bus_key(key_path_, 1);  // 0600, this run's only
    }
    daemon_killed_at_.assign(o_.kill_modules.size(), std::nullopt);
    swaps_.assign(o_.swap_modules.size(), SwapState{});
    stall_timing_.assign(o_.stalls.size(), std::nullopt);
    serials_ = names_;  // vdc-moduled's default serial is the module name
    disabled_since_restart_.assign(static_cast<std::size_t>(n_), false);
    zero_after_kill_s_.assign(static_cast<std::size_t>(n_), std::nullopt);
    zero_after_last_command_s_.assign(static_cast<std::size_t>(n_), std::nullopt);
}

// The floor of this run's bus (floor.hpp), measured before anything else runs on it, with the
// CPUs and priorities the master and the module side will have. A failure is reported, not
// fatal: the run itself does not depend on it.
void Run::measure_bus_floor(const RobotDescription& robot) {
    FloorOptions f;
    f.master_netns = topo_->master_ns();
    for (int k = 1; k <= n_; ++k) f.module_netns.push_back(topo_->module_ns(k));
    f.interface = bus_interface;
    f.ethertype = robot.protocol.ethertype;
    f.group = robot.protocol.group_mac;
    f.rate_hz = o_.rate_hz;
    f.cycles = o_.floor_cycles;
    f.master_priority = o_.master_priority;
    f.module_priority = o_.daemon_priority > 0 ? o_.daemon_priority : 1;
    f.master_cpu = o_.master_cpu;
    f.module_cpu = o_.daemons == "shared" ? o_.host_cpu : -1;
    f.rx_ring_frames = o_.rx_ring ? 64 : 0;
    f.module_spin_ns = o_.daemons == "shared" ? std::int64_t{o_.host_spin_us} * 1000 : 0;
    f.interrupt = &stop_;
    try {
        floor_ = measure_floor(f);
        log("bus floor, " + std::to_string(floor_->four_exchanges.cycles) + " cycles: four exchanges p50 " +
            fmt(floor_->four_exchanges.p50_us) + " us, p99 " + fmt(floor_->four_exchanges.p99_us) +
            " us; one request, " + std::to_string(n_) + " replies p50 " + fmt(floor_->one_to_n.p50_us) + " us");
    } catch (const std::exception& e) {
        floor_error_ = e.what();
        log(std::string("bus floor not measured: ") + e.what());
    }
}

void Run::start_processes() {
    if (o_.bus == "can") {
        can_link_ = arm_can_link(self_);
        add_vcan(can_link_, can_fd() ? 72 : 16);
        log(std::string("bus: ") + (can_fd() ? "CAN FD" : "classic CAN") + " vcan " + can_link_ +
            " in the root namespace (master and modules); watch it with: candump " + can_link_ + " or vdc-dump -i " +
            can_link_);
    } else {
        topo_ = std::make_unique<Topology>(self_, o_.bridge, n_);
        log("bus: bridge " + o_.bridge + ", namespaces " + topo_->master_ns() + " (master), " + topo_->module_ns(1) +
            ".." + topo_->module_ns(n_) + " (modules); watch it with: tcpdump -i " + o_.bridge + " ether proto 0x88b5");
        if (!o_.rogue.empty()) {
            rogue_ = std::make_unique<RogueStation>(*topo_, self_, o_.rogue_learning);
            log("rogue station: namespace " + rogue_namespace(self_) + ", bridge port " + rogue_host_link(self_) +
                (o_.rogue_learning ? "" : " (no MAC learning)"));
        }
    }

    const std::string shm = shm_name(self_);
    if (o_.keep_cpus_awake) {
        // SCHED_IDLE runs only when the CPU would otherwise idle, so every real task preempts it
        // at once, and the vCPU never halts (waking a halted vCPU costs tens to hundreds of µs).
        // The shell's $0 is the shm name, so the leftover scan would find a loop left behind.
        const long cpus = ::sysconf(_SC_NPROCESSORS_ONLN);
        for (long c = 0; c < cpus; ++c) {
            auto a = std::make_unique<Child>(
                "cpu " + std::to_string(c) + " keep-awake loop",
                std::vector<std::string>{"taskset", "-c", std::to_string(c), "chrt", "-i", "0", "sh", "-c",
                                         "while :; do :; done", shm},
                work("awake-" + std::to_string(c) + ".out"));
            a->start();
            awake_.push_back(std::move(a));
        }
        log("keeping " + std::to_string(cpus) + " CPUs awake (a SCHED_IDLE busy loop on each)");
    }
    if (o_.floor_cycles > 0 && topo_) measure_bus_floor(robot_);
    if (o_.floor_cycles > 0 && !topo_) floor_error_ = "the floor is measured on the Ethernet bus only";
    // After the floor: the floor is the bus's, unimpaired.
    if (!impair_plan_.empty()) {
        // FIFO 75 on the master's CPU: above the arm (60), below the master (80), which sleeps
        // while its frames are on the wire. Not on the module host's CPU: the host's polling
        // already takes most of its real-time budget, and forwarders there pushed it over the
        // kernel's 95 % limit (a 50 ms throttle: a module lost for 51 cycles with dup=1%).
        impair_ = std::make_unique<Impairments>(
            Impairments::Options{self_, bin("vdc-impair"), work_, o_.seed, 75, o_.master_cpu}, impair_plan_);
        impair_->start(*topo_);
        for (const auto& l : impair_plan_)
            log("impairment: vdc-impair on link " + l.target() + " (" + impair::to_string(l.spec) + "), seed " +
                std::to_string(impair_seed(o_.seed, l.module)));
    }
    if (stop_.load()) return;
    // The arm runs SCHED_FIFO (--sim-priority, default 60) below the daemons (70) and the
    // master (80): in real time it only has to step once a period, while a reply delayed by
    // its ≈91 µs RK4 step (12 modules) misses the master's deadline. This became possible once
    // the daemons' lock-step read stopped spinning (it blocks on a futex), which had starved
    // an arm placed below them.
    std::vector<std::string> sim_cmd;
    if (o_.sim_cpu >= 0) sim_cmd = {"taskset", "-c", std::to_string(o_.sim_cpu)};
    if (o_.sim_priority > 0)
        for (const std::string& a : {std::string("chrt"), std::string("-f"), std::to_string(o_.sim_priority)})
            sim_cmd.push_back(a);
    // Lock-step waits for every enabled module's torque, but at most two periods: when one
    // cycle's D never reaches a module (a late master cycle gives up on its replies), an
    // unbounded wait would stall every daemon's lock-step read, so their watchdogs would fire
    // and the whole run would be lost for one late cycle. After two periods the arm steps with
    // zero torque for the missing module and counts it (arm.json missed_commands).
    for (const std::string& a :
         {bin("vdc-sim-arm"), std::string("--robot"), robot_path_, std::string("--shm"), shm, std::string("--rate"),
          fmt(o_.rate_hz), std::string("--clock"), o_.clock, std::string("--perturb"), fmt(o_.perturb),
          std::string("--plant"), o_.plant,
          std::string("--seed"), std::to_string(o_.seed), std::string("--cycle-log"), work("arm.csv"), std::string("--json"),
          work("arm.json")})
        sim_cmd.push_back(a);
    if (o_.clock == "lockstep") {
        sim_cmd.push_back("--command-timeout");
        sim_cmd.push_back(fmt(2000.0 / o_.rate_hz));  // ms
    }
    sim_ = std::make_unique<Child>("vdc-sim-arm", sim_cmd, work("arm.out"));
    sim_->start();
    // The segment appears once the model is built; the daemons' SimulatedJoint needs it.
    const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(20);
    while (!seg_) {
        if (auto s = sim_->poll())
            throw std::runtime_error("vdc-sim-arm (pid " + std::to_string(sim_->pid()) + ") exited during start-up (" +
                                     s->text() + "): " + sim_->log_tail(5));
        if (std::chrono::steady_clock::now() > until)
            throw std::runtime_error("vdc-sim-arm did not create /dev/shm/" + shm + " within 20 s");
        if (stop_.load()) return;
        if (fs::exists("/dev/shm/" + shm)) {
            try {
                seg_.emplace(drv::sim::SharedSegment::open(shm));
                break;
            } catch (const std::exception&) {
                // created but not yet published (magic written last): try again
            }
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }

    if (o_.drives == "cia402") start_drives();

    if (o_.daemons == "shared") {
        // One process in the root namespace; on Ethernet it opens node K's socket inside vdcP-kK itself.
        std::vector<std::string> argv{bin("vdc-moduled"), "--module", "1-" + std::to_string(n_), "--bus", bus_arg(),
                                      "--cpu", std::to_string(o_.host_cpu), "--spin-us", std::to_string(o_.host_spin_us),
                                      "--log", work("modules.log"), "--json", work("module-{K}.json")};
        if (topo_) {
            argv.push_back("--netns");
            argv.push_back(run_prefix(self_) + "-k{K}");
        }
        if (!spare_robot_path_.empty()) {
            argv.push_back("--spare-robot");
            argv.push_back(spare_robot_path_);
        }
        for (auto& a : daemon_common(robot_path_)) argv.push_back(std::move(a));
        auto d = std::make_unique<Child>("vdc-moduled host of modules 1.." + std::to_string(n_), argv,
                                         work("modules.out"));
        d->start();
        daemons_.push_back(std::move(d));
    } else {
        for (int k = 1; k <= n_; ++k) {
            daemons_.push_back(per_module_daemon(k, robot_path_, "", ""));
            daemons_.back()->start();
        }
    }
    if (drives_) wait_for_drive_joints();
    // The daemons open their sockets in a few ms; the master's discovery must find them all.
    const auto settle = std::chrono::steady_clock::now() + std::chrono::milliseconds(300);
    while (std::chrono::steady_clock::now() < settle) {
        for (auto& d : daemons_)
            if (auto s = d->poll())
                throw std::runtime_error(d->name() + " (pid " + std::to_string(d->pid()) +
                                         ") exited during start-up (" + s->text() + "): " + d->log_tail(5));
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }

    master_ = std::make_unique<Child>("vdc-master", master_command(o_.duration_s, work(master_json_), work(master_csv_)),
                                      work("master.out"));
    master_->start();
    if (rogue_) {
        std::vector<std::string> module_ns;
        for (int k = 1; k <= n_; ++k) module_ns.push_back(topo_->module_ns(k));
        rogue_->start(bin("vdc-rogue"), split_blanks(o_.rogue), work_, module_ns);
        log("started vdc-rogue (pid " + std::to_string(rogue_->child()->pid()) + "): " +
            join_command(rogue_->child()->argv()));
    }
    if (o_.cyclictest) {
        CyclictestOptions c;
        c.priority = o_.master_priority;
        c.cpu = o_.master_cpu;
        c.interval_us = static_cast<int>(std::lround(1e6 / o_.rate_hz));
        c.duration_s = o_.duration_s + o_.startup_timeout_s;  // stopped with the master
        c.work_dir = work("cyclictest");
        try {
            cyclictest_ = std::make_unique<Cyclictest>(c);
            cyclictest_->start();
        } catch (const std::exception& e) {
            cyclictest_error_ = e.what();
            cyclictest_.reset();
            log(std::string("cyclictest not started: ") + e.what());
        }
    }
    log("started vdc-sim-arm (pid " + std::to_string(sim_->pid()) + "), " +
        (o_.daemons == "shared" ? "one vdc-moduled hosting " + std::to_string(n_) + " modules (pid " +
                                      std::to_string(daemons_.front()->pid()) + ")"
                                : std::to_string(n_) + " vdc-moduled") +
        ", vdc-master (pid " + std::to_string(master_->pid()) + ")");
}

// One simulated CiA 402 drive per module on the arm's segment, beside the arm (its CPU) and
// between it and the module host in priority: a SYNC is answered before the arm's next step.
void Run::start_drives() {
    DriveOptions d;
    d.owner = self_;
    d.segment = shm_name(self_);
    d.drive_sim = bin("vdc-drive-sim");
    d.work_dir = work_;
    d.cpu = o_.sim_cpu;
    d.priority = o_.sim_priority > 0 ? std::min(o_.sim_priority + 5, 99) : 0;
    drives_ = std::make_unique<Drives>(d, robot_.modules);
    drives_->start();
    log("drives: " + std::to_string(n_) + " vdc-drive-sim on " + drive_can_link(self_, 1) + ".." +
        drive_can_link(self_, n_) + ", node " + std::to_string(kDriveNode) + "; joints " + drives_->joint_uri() +
        "; watch one with: candump " + drive_can_link(self_, 1));
}

// The host configures the drives one after the other (NMT reset, boot-up, SDOs) before its
// first socket answers; the master's discovery (5 × 0.2 s) must not start before that.
void Run::wait_for_drive_joints() {
    const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(10 + 2 * n_);
    for (;;) {
        std::ifstream f(daemons_.front()->log_path());
        std::string line;
        int opened = 0;
        while (std::getline(f, line))
            if (line.find(", joint cia402:") != std::string::npos) ++opened;
        if (opened >= n_) return;
        if (auto s = daemons_.front()->poll())
            throw std::runtime_error(daemons_.front()->name() + " exited while configuring its drives (" + s->text() +
                                     "): " + daemons_.front()->log_tail(5));
        if (auto why = drives_->exited()) throw std::runtime_error(*why);
        if (std::chrono::steady_clock::now() > until)
            throw std::runtime_error("the module host did not configure its " + std::to_string(n_) +
                                     " CiA 402 drives in time: " + daemons_.front()->log_tail(5));
        if (stop_.load()) return;
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
}

std::vector<std::string> Run::master_command(double duration_s, const std::string& json_path,
                                             const std::string& csv_path) const {
    std::vector<std::string> argv{bin("vdc-master"), "--bus", bus_arg(), "--robot", robot_path_, "--rate",
                                  fmt(o_.rate_hz), "--duration", fmt(duration_s), "--profile", o_.profile,
                                  "--controller", o_.controller, "--trajectory", o_.trajectory, "--priority",
                                  std::to_string(o_.master_priority), "--cpu", std::to_string(o_.master_cpu), "--wait",
                                  o_.master_wait, "--rx-ring",
                                  std::to_string(o_.rx_ring && o_.master_wait == "spin" ? 256 : 0), "--hold-cycles",
                                  std::to_string(o_.hold_cycles)};
    if (!o_.on_loss.empty()) {
        argv.push_back("--on-loss");
        argv.push_back(o_.on_loss);
    }
    if (o_.auto_resume) argv.push_back("--auto-resume");
    if (!o_.status_socket.empty()) {
        argv.push_back("--status-socket");
        argv.push_back(o_.status_socket);
    }
    for (const std::string& a : {std::string("--json"), json_path, std::string("--cycle-log"), csv_path}) argv.push_back(a);
    if (o_.bus == "can") {
        argv.push_back("--can-bitrate");
        argv.push_back(o_.can_bitrate);
    }
    if (!key_path_.empty())
        for (const std::string& a : {std::string("--auth"), std::string("required"), std::string("--auth-key"), key_path_})
            argv.push_back(a);
    return master_side(argv);
}

std::vector<std::string> Run::daemon_common(const std::string& robot) const {
    const std::string joint_controller = o_.controller == "vdc" ? "vdc" : "torque";
    std::vector<std::string> a{"--robot", robot, "--joint", drives_ ? drives_->joint_uri() : "sim:" + shm_name(self_),
                               "--controller", joint_controller, "--watchdog-periods", std::to_string(o_.watchdog_periods),
                               "--priority", std::to_string(o_.daemon_priority), "--rx-ring",
                               std::to_string(o_.rx_ring ? 64 : 0)};
    if (!key_path_.empty())
        for (const std::string& s : {std::string("--auth"), std::string("required"), std::string("--auth-key"), key_path_})
            a.push_back(s);
    return a;
}

// Module K's own daemon in its namespace. `tag` (e.g. "-r1") names the log and output files of
// a spare's daemon; its --json is the module's, so module_diagnostics holds the spare's.
std::unique_ptr<Child> Run::per_module_daemon(int k, const std::string& robot, const std::string& serial,
                                              const std::string& tag) const {
    const std::string kk = std::to_string(k);
    std::vector<std::string> argv{bin("vdc-moduled"), "--bus", bus_arg(), "--module", kk, "--log",
                                  work("module-" + kk + tag + ".log"), "--json", work("module-" + kk + ".json")};
    for (auto& a : daemon_common(robot)) argv.push_back(std::move(a));
    if (!serial.empty()) {
        argv.push_back("--serial");
        argv.push_back(serial);
    }
    return std::make_unique<Child>("vdc-moduled module " + kk + " (" + module_name(k) + ")" +
                                       (tag.empty() ? std::string() : ", spare " + serial),
                                   module_side(k, argv), work("module-" + kk + tag + ".out"));
}

// A per-module daemon that a swap SIGKILLed and whose spare is not started yet.
bool Run::swapped_out(std::size_t i) const {
    if (o_.daemons != "per-module") return false;
    for (std::size_t j = 0; j < o_.swap_modules.size(); ++j)
        if (o_.swap_modules[j].module == static_cast<int>(i + 1) && swaps_[j].killed_ns && !swaps_[j].spare_ns)
            return true;
    return false;
}

void Run::supervise() {
    deadline_ = std::chrono::steady_clock::now() +
                std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                    std::chrono::duration<double>(o_.duration_s + o_.startup_timeout_s));
    const double period = 1.0 / o_.rate_hz;
    // After the master is killed, watch the arm this long: the watchdog needs a few periods;
    // the rest is margin for a loaded machine.
    const double observe_s = std::max(1.0, 50.0 * period);
    auto& seg = seg_->segment();
    for (;;) {
        if (const int sig = stop_.load()) {
            interrupted_ = sig;
            fail(std::string("interrupted by signal ") + std::to_string(sig) + " (" + ::strsignal(sig) + ")");
            return;
        }
        const std::int64_t now = mono_ns();
        if (master_killed_at_) {
            bool all_zero = true;
            for (int k = 0; k < n_; ++k) {
                auto& z = zero_after_kill_s_[static_cast<std::size_t>(k)];
                if (z) continue;
                drv::sim::StateSample st;
                const auto& slot = seg.slots[k];
                if (drv::sim::read_state(slot, st) && st.applied_torque == 0.0 &&
                    slot.enabled.load(std::memory_order_acquire) == 0) {
                    z = 1e-9 * static_cast<double>(now - master_kill_ns_);
                    const std::int64_t last = slot.last_command_ns.load(std::memory_order_acquire);
                    if (last > 0)
                        zero_after_last_command_s_[static_cast<std::size_t>(k)] =
                            1e-9 * static_cast<double>(now - last);
                } else {
                    all_zero = false;
                }
            }
            if (all_zero || 1e-9 * static_cast<double>(now - master_kill_ns_) > observe_s) return;
        } else if (auto s = master_->poll()) {
            log(master_->name() + " exited (" + s->text() + ")");
            return;
        }
        for (std::size_t i = 0; i < daemons_.size(); ++i) {
            auto s = daemons_[i]->poll();
            if (!s) continue;
            bool injected = swapped_out(i);  // a per-module daemon we killed ourselves
            for (std::size_t j = 0; j < o_.kill_modules.size(); ++j)
                if (o_.daemons == "per-module" && o_.kill_modules[j].module == static_cast<int>(i + 1) &&
                    daemon_killed_at_[j])
                    injected = true;
            if (injected) continue;
            fail(daemons_[i]->name() + " (pid " + std::to_string(daemons_[i]->pid()) + ") exited early (" + s->text() +
                 "); last output: " + daemons_[i]->log_tail(5));
            return;
        }
        if (drives_)
            if (auto why = drives_->exited()) {
                fail(*why);
                return;
            }
        if (auto s = sim_->poll()) {
            fail("vdc-sim-arm (pid " + std::to_string(sim_->pid()) + ") exited early (" + s->text() +
                 "); last output: " + sim_->log_tail(5));
            return;
        }
        if (!enabled_ns_) {
            for (int k = 0; k < n_; ++k)
                if (seg.slots[k].enabled.load(std::memory_order_acquire)) {
                    enabled_ns_ = now;
                    log("arm enabled; fault-injection times count from here");
                    start_soak(now);
                    break;
                }
        } else {
            inject_faults(1e-9 * static_cast<double>(now - *enabled_ns_));
            watch_recovery(mono_ns());
            // Samples while the master cycles: densely in its last 3 s, so that its end is read
            // just before its cycles end, and none after (its exit works out the run's
            // statistics, 24 MB for an hour: not the running program's memory). The arm and the
            // module side are read once more at the end (Run::stop).
            const double t = 1e-9 * static_cast<double>(now - *enabled_ns_);
            if (soak_ && t < o_.duration_s) soak_->tick(mono_ns(), t >= o_.duration_s - 3.0);
        }
        if (std::chrono::steady_clock::now() > deadline_) {
            fail(master_->name() + " did not finish within --duration + --startup-timeout (" +
                 fmt(o_.duration_s + o_.startup_timeout_s) + " s" +
                 (restart_killed_ns_ ? std::string(", the restarted master's from its start") : std::string()) +
                 "); last output: " + master_->log_tail(5));
            return;
        }
        std::this_thread::sleep_for(std::chrono::microseconds(500));
    }
}

// Every injection whose time has come (t: s after the arm was first enabled).
void Run::inject_faults(double t) {
    for (std::size_t j = 0; j < o_.kill_modules.size(); ++j) {
        if (daemon_killed_at_[j] || t < o_.kill_modules[j].at_s) continue;
        const int k = o_.kill_modules[j].module;
        if (o_.daemons == "shared") {
            // Close node K inside the host: it stops answering, torque off, brake on.
            auto& h = daemons_.front();
            h->queue_signal(SIGUSR2, k);
            log("fault injection: close module " + std::to_string(k) + " (" + module_name(k) + ") in " + h->name() +
                " (pid " + std::to_string(h->pid()) + ") at " + fmt(t) + " s");
        } else {
            auto& d = daemons_[static_cast<std::size_t>(k - 1)];
            d->signal(SIGKILL);
            log("fault injection: SIGKILL " + d->name() + " (pid " + std::to_string(d->pid()) + ") at " + fmt(t) +
                " s");
        }
        daemon_killed_at_[j] = t;
    }
    for (std::size_t j = 0; j < o_.swap_modules.size(); ++j) {
        const ModuleSwap& w = o_.swap_modules[j];
        SwapState& st = swaps_[j];
        const int k = w.module;
        const auto ki = static_cast<std::size_t>(k - 1);
        if (!st.killed_ns && t >= w.at_s) {
            st.serial_before = serials_[ki];
            if (o_.daemons == "shared") {
                auto& h = daemons_.front();
                h->queue_signal(SIGUSR2, k);
                st.killed_ns = mono_ns();
                log("fault injection: swap module " + std::to_string(k) + " (" + module_name(k) + "): closed in " +
                    h->name() + " (pid " + std::to_string(h->pid()) + ") at " + fmt(t) + " s; spare in " +
                    fmt(w.delay_s) + " s");
            } else {
                auto& d = daemons_[ki];
                d->signal(SIGKILL);
                st.killed_ns = mono_ns();
                log("fault injection: swap module " + std::to_string(k) + ": SIGKILL " + d->name() + " (pid " +
                    std::to_string(d->pid()) + ") at " + fmt(t) + " s; spare in " + fmt(w.delay_s) + " s");
            }
        }
        if (st.killed_ns && !st.spare_ns && t >= w.at_s + w.delay_s) {
            // The shared host numbers a module's spares from the serial it started with (m3-r1,
            // m3-r2, ...); a per-module spare gets the swapped daemon's serial plus -r1.
            int earlier = 0;
            for (std::size_t i = 0; i < swaps_.size(); ++i)
                earlier += i != j && o_.swap_modules[i].module == k && swaps_[i].spare_ns ? 1 : 0;
            st.serial_after = o_.daemons == "shared" ? names_[ki] + "-r" + std::to_string(earlier + 1)
                                                     : serials_[ki] + "-r1";
            if (o_.daemons == "shared") {
                // A fresh node for position K: serial <name>-rN, unconfigured, the same MAC, the
                // descriptor of --spare-robot's module K if the host was given one.
                auto& h = daemons_.front();
                h->queue_signal(SIGRTMIN, k);
                st.spare_ns = mono_ns();
                log("fault injection: spare for module " + std::to_string(k) + " (serial " + st.serial_after +
                    ") in " + h->name() + " at " + fmt(t) + " s");
            } else {
                swapped_daemons_.push_back({k, std::move(daemons_[ki])});
                const std::string robot = spare_robot_path_.empty() ? robot_path_ : spare_robot_path_;
                daemons_[ki] = per_module_daemon(k, robot, st.serial_after, "-r" + std::to_string(j + 1));
                daemons_[ki]->start();
                st.spare_ns = mono_ns();
                log("fault injection: spare for module " + std::to_string(k) + ": started " + daemons_[ki]->name() +
                    " (pid " + std::to_string(daemons_[ki]->pid()) + ") at " + fmt(t) + " s");
            }
            serials_[ki] = st.serial_after;
        }
    }
    for (std::size_t j = 0; j < o_.stalls.size(); ++j) {
        const Stall& st = o_.stalls[j];
        if (stall_timing_[j] || t < st.at_s) continue;
        Child& c = st.module == 0 ? *master_
                   : o_.daemons == "shared" ? *daemons_.front()
                                            : *daemons_[static_cast<std::size_t>(st.module - 1)];
        const auto period_ns = static_cast<std::int64_t>(std::llround(1e9 / o_.rate_hz));
        if (!c.running()) continue;
        stall_timing_[j] = stall_process(c.pid(), static_cast<std::int64_t>(st.periods) * period_ns);
        log("fault injection: stalled " + c.name() + " (pid " + std::to_string(c.pid()) + ") for " +
            std::to_string(st.periods) + " periods at " + fmt(t) + " s: SIGSTOP to SIGCONT " +
            fmt(1e-6 * static_cast<double>(stall_timing_[j]->continued_ns - stall_timing_[j]->stopped_ns)) + " ms");
    }
    if (o_.kill_master_at_s && !master_killed_at_ && t >= *o_.kill_master_at_s) {
        master_->signal(SIGKILL);
        master_kill_ns_ = mono_ns();
        master_killed_at_ = t;
        log("fault injection: SIGKILL vdc-master (pid " + std::to_string(master_->pid()) + ") at " + fmt(t) + " s");
    }
    if (o_.restart_master_at_s && !restart_killed_ns_ && t >= *o_.restart_master_at_s) {
        master_->signal(SIGKILL);
        restart_killed_ns_ = mono_ns();
        for (const auto& d : daemons_) daemon_pids_at_restart_.push_back(d->pid());
        log("fault injection: SIGKILL vdc-master (pid " + std::to_string(master_->pid()) + ") at " + fmt(t) +
            " s; starting a new one");
        first_master_ = std::move(master_);
        // The rest of the run, so it ends where it would have; its own report and log.
        const double remaining = std::max(0.1, o_.duration_s - *o_.restart_master_at_s);
        master_json_ = "master-2.json";
        master_csv_ = "master-2.csv";
        master_ = std::make_unique<Child>("vdc-master (restarted)",
                                          master_command(remaining, work(master_json_), work(master_csv_)),
                                          work("master-2.out"));
        master_->start();
        restart_started_ns_ = mono_ns();
        deadline_ = std::max(deadline_, std::chrono::steady_clock::now() +
                                            std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                                std::chrono::duration<double>(remaining + o_.startup_timeout_s)));
        log("started " + master_->name() + " (pid " + std::to_string(master_->pid()) + ") with --duration " +
            fmt(remaining));
    }
}

// The arm's shared memory after an injection: when every module was braked after a swap's
// kill, and when every module was enabled again after a master restart.
void Run::watch_recovery(std::int64_t now) {
    auto& seg = seg_->segment();
    for (std::size_t j = 0; j < swaps_.size(); ++j) {
        SwapState& st = swaps_[j];
        if (!st.killed_ns || st.braked_ns) continue;
        const int swapped = o_.swap_modules[j].module - 1;
        // Every joint, the swapped one too: a SIGKILLed per-module daemon cannot engage its
        // brake (the arm's command timeout only zeroes its torque), so there that joint is
        // braked only when its spare's daemon engages the brake.
        bool all = true;
        for (int k = 0; k < n_ && all; ++k) {
            drv::sim::StateSample s;
            const auto& slot = seg.slots[k];
            if (!drv::sim::read_state(slot, s) || s.applied_torque != 0.0 ||
                slot.brake.load(std::memory_order_acquire) == 0)
                all = false;
        }
        if (all) {
            st.braked_ns = now;
            log("every module braked " + fmt(1e-9 * static_cast<double>(now - *st.killed_ns)) +
                " s after the swap of module " + std::to_string(swapped + 1));
        }
    }
    if (restart_killed_ns_ && !restart_running_ns_) {
        bool all = true;
        for (int k = 0; k < n_; ++k) {
            const auto ki = static_cast<std::size_t>(k);
            const bool enabled = seg.slots[k].enabled.load(std::memory_order_acquire) != 0;
            if (!enabled) disabled_since_restart_[ki] = true;
            if (!enabled || !disabled_since_restart_[ki]) all = false;
        }
        if (all) {
            restart_running_ns_ = now;
            log("every module enabled again " + fmt(1e-9 * static_cast<double>(now - *restart_killed_ns_)) +
                " s after the master was killed");
        }
    }
}

void Run::stop_processes() {
    using std::chrono::milliseconds;
    if (rogue_) rogue_->stop(milliseconds(3000));  // first: its report, and no frame of it at the end
    if (master_) master_->stop(milliseconds(3000));
    if (first_master_) first_master_->stop(milliseconds(1000));
    if (cyclictest_) {
        try {
            cyclictest_result_ = cyclictest_->stop();
        } catch (const std::exception& e) {
            cyclictest_error_ = e.what();
        }
        cyclictest_.reset();
    }
    for (auto& d : daemons_) d->signal(SIGTERM);
    for (auto& d : daemons_) d->stop(milliseconds(3000));
    for (auto& d : swapped_daemons_) d.child->stop(milliseconds(1000));
    if (drives_) drive_problems_ = drives_->stop();  // after the host has disabled them
    seg_.reset();
    // The arm writes its per-cycle truth log when it stops: give it time.
    if (sim_) sim_->stop(milliseconds(20000));
    for (auto& a : awake_) a->stop(milliseconds(1000));
    if (impair_) impair_->stop(milliseconds(3000));  // last: the bus carries frames to the end
}

json Run::collect() {
    std::string err;
    // The run's figures are the final master's (after --restart-master-at, the new one's).
    json master = read_json_file(work(master_json_), &err);
    json report = json::object();
    if (master.is_object()) {
        report = master;
    } else {
        report["master_json_error"] = err;
    }
    for (const char* const* k = required_summary_keys(); *k; ++k)
        if (!report.contains(*k)) report[*k] = nullptr;
    // What vdc-hil knows itself, where the master could not say.
    if (report["modules"].is_null()) report["modules"] = n_;
    if (report["rate_hz"].is_null()) report["rate_hz"] = o_.rate_hz;
    if (report["duration_s"].is_null()) report["duration_s"] = o_.duration_s;
    if (report["controller"].is_null()) report["controller"] = o_.controller;
    if (report["profile"].is_null()) report["profile"] = o_.profile;
    for (const char* k : {"stopped_reason", "lost_module"})
        if (!report.contains(k)) report[k] = nullptr;
    report["clock"] = o_.clock;
    report["perturb"] = o_.perturb;
    report["seed"] = o_.seed;
    report["trajectory"] = o_.trajectory;
    report["robot_file"] = o_.robot_file.empty() ? json(nullptr) : json(o_.robot_file);
    report["module_names"] = names_;
    report["bridge"] = o_.bridge;
    report["daemons"] = o_.daemons;
    report["drives"] = o_.drives;
    report["bus"] = o_.bus;
    report["auth"] = o_.auth;
    if (drives_) report["drive_sims"] = drives_->report();
    report["keep_cpus_awake"] = o_.keep_cpus_awake;
    report["hold_cycles"] = o_.hold_cycles;
    report["watchdog_periods"] = o_.watchdog_periods;
    report["on_loss"] = o_.on_loss.empty() ? json("master default") : json(o_.on_loss);
    report["auto_resume"] = o_.auto_resume;

    json procs = json::array();
    auto proc = [&](const std::string& role, const std::unique_ptr<Child>& c, json extra) {
        if (!c) return;
        extra["role"] = role;
        extra["name"] = c->name();
        extra["pid"] = c->pid();
        extra["status"] = status_json(c->poll());
        extra["command"] = join_command(c->argv());
        procs.push_back(extra);
    };
    proc("sim", sim_, json::object());
    if (o_.daemons == "shared") {
        if (!daemons_.empty()) proc("module-host", daemons_.front(), json{{"modules", names_}});
    } else {
        for (std::size_t i = 0; i < daemons_.size(); ++i)
            proc("daemon", daemons_[i],
                 json{{"module", i + 1}, {"module_name", names_[i]}, {"serial", serials_[i]}, {"swapped_out", false}});
        // Daemons that a swap killed (their spares are in the list above).
        for (const auto& d : swapped_daemons_)
            proc("daemon", d.child,
                 json{{"module", d.module}, {"module_name", module_name(d.module)}, {"swapped_out", true}});
    }
    proc("master", first_master_, json{{"instance", 1}, {"restarted", true}});
    proc("master", master_, json{{"instance", first_master_ ? 2 : 1}, {"restarted", false}});
    if (rogue_) proc("rogue", rogue_->child(), json::object());
    report["processes"] = procs;
    if (master_) {
        // The final master's: vdc-hil's exit code is its.
        report["master_exit"] = status_json(master_->poll());
        report["master_output_tail"] = master_->log_tail(8);
    }
    report["recovery"] = recovery_records(report);
    if (rogue_) report["rogue"] = rogue_->report();
    if (impair_) report["impairments"] = impair_->report();

    json fi = json::object();
    json kills = json::array();
    for (std::size_t j = 0; j < o_.kill_modules.size(); ++j)
        kills.push_back({{"module", o_.kill_modules[j].module},
                         {"how", o_.daemons == "shared" ? "closed in the host" : "SIGKILL of its daemon"},
                         {"module_name", module_name(o_.kill_modules[j].module)},
                         {"planned_s", o_.kill_modules[j].at_s},
                         {"killed_at_s", daemon_killed_at_[j] ? json(*daemon_killed_at_[j]) : json(nullptr)}});
    if (!kills.empty()) fi["module_kills"] = kills;
    if (o_.kill_master_at_s) {
        json zk = json::array(), zl = json::array();
        for (int k = 0; k < n_; ++k) {
            const auto& a = zero_after_kill_s_[static_cast<std::size_t>(k)];
            const auto& b = zero_after_last_command_s_[static_cast<std::size_t>(k)];
            zk.push_back(a ? json(*a) : json(nullptr));
            zl.push_back(b ? json(*b) : json(nullptr));
        }
        fi["master_kill"] = {{"planned_s", *o_.kill_master_at_s},
                             {"at_s", master_killed_at_ ? json(*master_killed_at_) : json(nullptr)},
                             {"torque_zero_after_kill_s", zk},
                             {"torque_zero_after_last_command_s", zl}};
    }
    json swaps = json::array();
    for (std::size_t j = 0; j < o_.swap_modules.size(); ++j) {
        const ModuleSwap& w = o_.swap_modules[j];
        const SwapState& st = swaps_[j];
        auto at = [&](const std::optional<std::int64_t>& ns) {
            return ns && enabled_ns_ ? json(1e-9 * static_cast<double>(*ns - *enabled_ns_)) : json(nullptr);
        };
        swaps.push_back({{"module", w.module},
                         {"module_name", module_name(w.module)},
                         {"how", o_.daemons == "shared" ? "closed in the host, then a fresh node (SIGRTMIN)"
                                                        : "SIGKILL of its daemon, then a fresh daemon"},
                         {"planned_s", w.at_s},
                         {"delay_s", w.delay_s},
                         {"killed_at_s", at(st.killed_ns)},
                         {"spare_started_at_s", at(st.spare_ns)},
                         {"spare_serial", st.spare_ns ? json(st.serial_after) : json(nullptr)},
                         {"spare_robot", spare_robot_path_.empty() ? json(nullptr) : json(spare_robot_path_)}});
    }
    if (!swaps.empty()) fi["module_swaps"] = swaps;
    json stalls = json::array();
    for (std::size_t j = 0; j < o_.stalls.size(); ++j) {
        const Stall& st = o_.stalls[j];
        const auto& tm = stall_timing_[j];
        const auto at = [&](std::int64_t ns) {
            return enabled_ns_ ? json(1e-9 * static_cast<double>(ns - *enabled_ns_)) : json(nullptr);
        };
        stalls.push_back({{"target", st.module == 0 ? std::string("master")
                                     : o_.daemons == "shared" ? "the module host (every module)"
                                                              : "module " + std::to_string(st.module) + "'s daemon"},
                          {"module", st.module},
                          {"planned_s", st.at_s},
                          {"periods", st.periods},
                          {"requested_s", static_cast<double>(st.periods) / o_.rate_hz},
                          {"stopped_at_s", tm ? at(tm->stopped_ns) : json(nullptr)},
                          {"stalled_s", tm ? json(1e-9 * static_cast<double>(tm->continued_ns - tm->stopped_ns))
                                           : json(nullptr)},
                          {"sched_fifo", tm ? json(tm->fifo) : json(nullptr)}});
    }
    if (!stalls.empty()) fi["stalls"] = stalls;
    if (o_.restart_master_at_s)
        fi["master_restart"] = {{"planned_s", *o_.restart_master_at_s},
                                {"killed_at_s", restart_killed_ns_ && enabled_ns_
                                                    ? json(1e-9 * static_cast<double>(*restart_killed_ns_ - *enabled_ns_))
                                                    : json(nullptr)}};
    report["fault_injection"] = fi;

    auto stats = [](const FloorStats& f) {
        return json{{"p50_us", f.p50_us}, {"p99_us", f.p99_us}, {"max_us", f.max_us}, {"cycles", f.cycles},
                    {"lost_replies", f.lost_replies}};
    };
    if (floor_) {
        json fl{{"one_to_n", stats(floor_->one_to_n)},
                {"four_exchanges", stats(floor_->four_exchanges)},
                {"send_errors", floor_->send_errors}};
        const json& comm = report["comm_us"];
        if (comm.is_object() && comm["p50"].is_number() && floor_->four_exchanges.p50_us > 0) {
            fl["comm_p50_over_floor_p50"] = comm["p50"].get<double>() / floor_->four_exchanges.p50_us;
            fl["comm_p99_over_floor_p99"] = comm["p99"].get<double>() / floor_->four_exchanges.p99_us;
        }
        report["floor"] = fl;
    } else {
        report["floor"] = nullptr;
        if (!floor_error_.empty()) report["floor_error"] = floor_error_;
    }
    if (cyclictest_result_) {
        const auto& c = *cyclictest_result_;
        json cj{{"p50_us", c.p50_us}, {"p99_us", c.p99_us}, {"max_us", c.max_us}, {"samples", c.samples},
                {"overflows", c.overflows}};
        const json& w = report["wakeup_latency_us"];
        if (w.is_object() && w["p99"].is_number() && c.p99_us > 0)
            cj["master_wakeup_p99_over_cyclictest_p99"] = w["p99"].get<double>() / c.p99_us;
        report["cyclictest"] = cj;
    } else if (o_.cyclictest) {
        report["cyclictest"] = nullptr;
        report["cyclictest_error"] = cyclictest_error_;
    }

    json arm = read_json_file(work("arm.json"), &err);
    if (arm.is_object()) {
        arm.erase("true_parameters");  // bulky; kept in the arm's own JSON with --keep-logs
        report["arm"] = arm;
    } else {
        report["arm"] = nullptr;
        report["arm_json_error"] = err;
    }
    json diag = json::array();
    for (int k = 1; k <= n_; ++k) diag.push_back(read_json_file(work("module-" + std::to_string(k) + ".json")));
    report["module_diagnostics"] = diag;
    report["logs"] = temp_work_ ? json(nullptr) : json(work_);
    report["soak"] = soak_ ? soak_->report(master, report["arm"], diag) : nullptr;
    return report;
}

// One record per swap and per master restart (recovery.hpp), from what vdc-hil saw, the final
// master's events and its per-cycle log.
json Run::recovery_records(const json& master_report) {
    json out = json::array();
    if (!enabled_ns_) return out;
    const std::vector<MasterEvent> events = master_events(master_report);
    std::optional<TrackingLog> log;
    std::string log_error;
    if (!o_.swap_modules.empty()) {
        try {
            log = read_tracking_log(work(master_csv_));
        } catch (const std::exception& e) {
            log_error = e.what();
        }
    }
    for (std::size_t j = 0; j < o_.swap_modules.size(); ++j) {
        const SwapState& st = swaps_[j];
        if (!st.killed_ns) continue;
        SwapObservation w;
        w.module = o_.swap_modules[j].module;
        w.module_name = module_name(w.module);
        w.serial_before = st.serial_before;
        w.enabled_ns = *enabled_ns_;
        w.killed_ns = *st.killed_ns;
        w.spare_started_ns = st.spare_ns;
        w.braked_ns = st.braked_ns;
        w.period_s = 1.0 / o_.rate_hz;
        for (std::size_t i = 0; i < swaps_.size(); ++i)  // the next swap's kill ends this one's events
            if (swaps_[i].killed_ns && *swaps_[i].killed_ns > w.killed_ns &&
                (!w.until_ns || *swaps_[i].killed_ns < *w.until_ns))
                w.until_ns = *swaps_[i].killed_ns;
        json r = recovery_record(w, events, log ? &*log : nullptr);
        r["kind"] = "swap";
        if (!log_error.empty()) r["log_error"] = log_error;
        out.push_back(r);
    }
    if (restart_killed_ns_) {
        RestartObservation r;
        r.enabled_ns = *enabled_ns_;
        r.killed_ns = *restart_killed_ns_;
        r.new_master_started_ns = restart_started_ns_;
        r.running_ns = restart_running_ns_;
        if (first_master_) {
            r.first_master_pid = first_master_->pid();
            r.first_master_exit = status_json(first_master_->poll());
        }
        if (master_) r.new_master_pid = master_->pid();
        r.daemon_pids = daemon_pids_at_restart_;
        json j = master_restart_record(r);
        j["kind"] = "master_restart";
        out.push_back(j);
    }
    return out;
}

void Run::teardown(json& report) {
    std::vector<std::string> problems;
    stop_processes();
    if (topo_) problems = topo_->teardown();
    problems.insert(problems.end(), drive_problems_.begin(), drive_problems_.end());
    topo_.reset();
    if (!can_link_.empty()) {
        const CommandResult r = run_command({"ip", "link", "del", "dev", can_link_});
        if (!r.status.ok() && fs::exists(fs::path("/sys/class/net") / can_link_))
            problems.push_back("ip link del " + can_link_ + ": " + r.output);
        can_link_.clear();
    }
    std::error_code ec;
    fs::remove("/dev/shm/" + shm_name(self_), ec);  // the arm unlinks it itself unless it was killed
    const Leftovers left = scan_leftovers(self_);
    report["teardown"] = {{"clean", left.empty() && problems.empty()}, {"left", left.describe()}, {"problems", problems}};
    if (!left.empty()) fail("teardown left: " + left.describe());
}

int Run::execute() {
    prepare();
    json report;
    try {
        start_processes();
        if (!stop_.load()) supervise();
        else interrupted_ = stop_.load();
        if (soak_) soak_->end(mono_ns());  // before the stop: the arm and the daemons still run
    } catch (const std::exception& e) {
        fail(e.what());
    }
    stop_processes();
    report = collect();
    teardown(report);

    int code = 0;
    const auto ms = master_ ? master_->poll() : std::nullopt;
    if (interrupted_) {
        code = 128 + interrupted_;
        if (failure_.empty()) failure_ = "interrupted";
    } else if (!failure_.empty()) {
        code = 1;
    } else if (!ms || !ms->ok()) {
        code = 1;
        failure_ = "vdc-master " + (ms ? ms->text() : std::string("did not run")) +
                   (report["stopped_reason"].is_string() ? ": " + report["stopped_reason"].get<std::string>()
                                                         : std::string());
    }
    if (o_.soak_check && code == 0) {
        const json& sf = report["soak"].is_object() ? report["soak"]["failures"] : json();
        if (!sf.is_array()) {
            failure_ = "soak: no soak figures (the arm was never enabled)";
            code = 1;
        } else if (!sf.empty()) {
            failure_ = "soak: " + sf.front().get<std::string>() + (sf.size() > 1 ? " (and more, see soak.failures)" : "");
            code = 1;
        }
    }
    report["failure"] = failure_.empty() ? json(nullptr) : json(failure_);
    report["exit_code"] = code;

    if (!o_.plot_file.empty()) {
        try {
            write_plot(work(master_csv_), fs::absolute(o_.plot_file).string(),
                       "vdc-hil: " + std::to_string(n_) + " modules, " + fmt(o_.rate_hz) + " Hz, " + o_.controller +
                           ", " + o_.profile + ", clock " + o_.clock + ", perturb " + fmt(o_.perturb),
                       work("plot.gp"));
            report["plot"] = o_.plot_file;
        } catch (const std::exception& e) {
            report["plot"] = nullptr;
            report["plot_error"] = e.what();
            log(e.what());
            if (code == 0) code = 1;
            report["exit_code"] = code;
        }
    }
    if (!o_.json_file.empty()) support::write_json(report, o_.json_file);
    if (!o_.quiet) std::cout << human_summary(report) << std::flush;
    if (o_.soak_check && report["soak"].is_object()) std::cout << soak_table(report["soak"]) << std::flush;
    if (!temp_work_ && !o_.quiet) std::cout << "  logs in " << work_ << "\n";
    return code;
}

}  // namespace

int run_hil(const HilOptions& options, const std::atomic<int>& stop_signal) {
    Run run(options, stop_signal);
    try {
        return run.execute();
    } catch (const BadInput& e) {
        spdlog::error("{}", e.what());
        return 2;
    } catch (const std::exception& e) {
        spdlog::error("{}", e.what());
        return 1;
    }
}

}  // namespace vdc::hil
