// vdc-hil: hardware in the loop on one machine. One network namespace per module and one for
// the master, veth pairs to a Linux bridge, the virtual arm, the module daemons and the master;
// runs, merges the reports, plots, and tears everything down (docs/hil.md).
#include <signal.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <atomic>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "harness.hpp"
#include "impair.hpp"
#include "vdcbus/protocol/config.hpp"
#include "vdcbus/support/command_line.hpp"
#include "vdcbus/support/program_log.hpp"

namespace {

std::atomic<int> g_signal{0};
void on_signal(int sig) { g_signal.store(sig); }

std::string own_bin_dir() {
    std::error_code ec;
    auto p = std::filesystem::read_symlink("/proc/self/exe", ec);
    return ec ? std::string(".") : p.parent_path().string();
}

}  // namespace

int main(int argc, char** argv) {
    vdc::hil::HilOptions o;
    o.base_robot = vdc::hil::default_base_robot();
    o.bin_dir = own_bin_dir();
    std::vector<std::string> kill_daemon, swap_module, stall_module, stall_master;
    double kill_master_at = -1.0;
    std::optional<double> restart_master_at;

    CLI::App app{
        "vdc-hil: hardware in the loop on one machine. Builds a bus of network namespaces (one per module, one\n"
        "for the master) joined by veth pairs to a Linux bridge, starts the virtual arm (vdc-sim-arm), one\n"
        "vdc-moduled per module and vdc-master, runs, writes the merged JSON summary and the plot, and tears\n"
        "everything down (also on Ctrl-C, on a crash of any part, and debris of an earlier run). Needs root.\n"
        "Watch the bus with: tcpdump -i vdcbr0 ether proto 0x88b5. See docs/hil.md."};
    auto* robot = app.add_option("--robot", o.robot_file, "Robot file (YAML, docs/robot-file.md)")
                      ->check(CLI::ExistingFile);
    auto* modules = app.add_option("--modules", o.modules,
                                   "N copies of the first module of --base-robot (named m1..mN), instead of --robot")
                        ->check(CLI::Range(1, 64));
    robot->excludes(modules);
    modules->excludes(robot);
    app.add_option("--base-robot", o.base_robot, "The robot file whose first module --modules replicates")
        ->check(CLI::ExistingFile)
        ->capture_default_str();
    app.add_option("--rate", o.rate_hz, "Control rate in Hz")->check(CLI::Range(10.0, 10000.0))->capture_default_str();
    app.add_option("--duration", o.duration_s, "Seconds of control (the master's --duration)")
        ->check(CLI::Range(0.1, 3600.0))
        ->capture_default_str();
    app.add_option("--profile", o.profile, "Wire profile: compact16 (16-bit values, q-dot re-created) or full32")
        ->check(CLI::IsMember(std::vector<std::string>(vdc::proto::kProfileNames.begin(), vdc::proto::kProfileNames.end())))
        ->capture_default_str();
    app.add_option("--controller", o.controller,
                   "vdc (distributed VDC), ctc (centralised computed torque) or pid (independent joint PID); for ctc "
                   "and pid the daemons run --controller torque")
        ->check(CLI::IsMember({"vdc", "ctc", "pid"}))
        ->capture_default_str();
    app.add_option("--trajectory", o.trajectory,
                   "The master's trajectory: standard|hold|sine|quintic|csv:FILE|stream:SOCKET (passed on as it is; "
                   "with stream, a client program streams set-points to SOCKET, docs/streaming.md)")
        ->capture_default_str();
    app.add_option("--perturb", o.perturb,
                   "The virtual arm's true parameters differ from the robot file by up to this fraction, in [0, 1)")
        ->check(CLI::Range(0.0, 0.999999))
        ->capture_default_str();
    app.add_option("--seed", o.seed, "Seed of the perturbation")->capture_default_str();
    app.add_option("--plant", o.plant, "The virtual arm's plant, passed on to vdc-sim-arm: ideal, or realistic "
                                       "(encoder, noise, friction, ripple, elastic joints, current lag; "
                                       "docs/sim-arm.md)")
        ->check(CLI::IsMember({"ideal", "realistic"}))
        ->capture_default_str();
    app.add_option("--clock", o.clock,
                   "The virtual arm's clock: realtime (the arm moves on wall-clock time whether or not a torque "
                   "arrived, like real hardware: the default) or lockstep (one period per cycle of torques: "
                   "deterministic, used by the tests)")
        ->check(CLI::IsMember({"lockstep", "realtime"}))
        ->capture_default_str();
    app.add_option("--json", o.json_file, "Write the merged JSON summary here (fields: docs/hil.md)");
    app.add_option("--status-socket", o.status_socket,
                   "Passed on as vdc-master --status-socket: vdc-ctl status --socket PATH reads the running master");
    app.add_option("--plot", o.plot_file, "Write a PNG (gnuplot): q and q_d per joint, tracking error, histogram of "
                                          "the communication time");
    app.add_option("--bridge", o.bridge, "Name of the Linux bridge in the root namespace (at most 15 characters)")
        ->check([](const std::string& s) {
            return s.empty() || s.size() > 15 || s.find_first_of("/ \t") != std::string::npos
                       ? std::string("a link name of 1..15 characters without '/' or blanks")
                       : std::string();
        })
        ->capture_default_str();
    app.add_option("--keep-logs", o.keep_logs, "Keep every process's log, CSV and JSON in this directory "
                                               "(default: a temporary directory, removed at exit)");
    app.add_option("--bin-dir", o.bin_dir, "Where vdc-sim-arm, vdc-moduled and vdc-master are")->capture_default_str();
    app.add_option("--startup-timeout", o.startup_timeout_s,
                   "Seconds allowed beyond --duration for start-up (discovery, configuration, smooth start)")
        ->check(CLI::Range(1.0, 600.0))
        ->capture_default_str();
    app.add_option("--hold-cycles", o.hold_cycles, "The master's --hold-cycles: a module's reply may be missing this many cycles in a row before the arm is stopped")->check(CLI::Range(0, 1000))
        ->capture_default_str();
    app.add_option("--watchdog-periods", o.watchdog_periods, "The modules' --watchdog-periods: no valid D for this many periods -> torque off, fault")
        ->check(CLI::Range(1, 1000))
        ->capture_default_str();
    app.add_option("--master-priority", o.master_priority, "The master's SCHED_FIFO priority (--priority)")
        ->check(CLI::Range(1, 99))
        ->capture_default_str();
    app.add_option("--daemon-priority", o.daemon_priority,
                   "The daemons' SCHED_FIFO priority (vdc-moduled --priority; 0 = SCHED_OTHER)")
        ->check(CLI::Range(0, 99))
        ->capture_default_str();
    app.add_option("--master-wait", o.master_wait,
                   "vdc-master --wait: sleep (a wake-up per reply: the default) or spin (poll the receive ring "
                   "through the reply windows: faster, but the master then counts a few replies lost that a "
                   "capture of the bridge shows in time, docs/results.md)")
        ->check(CLI::IsMember({"spin", "sleep"}))
        ->capture_default_str();
    app.add_flag("!--no-rx-ring", o.rx_ring, "daemons (and a spinning master) receive with recvmsg instead of a PACKET_RX_RING");
    app.add_option("--master-cpu", o.master_cpu, "The master's CPU (--cpu)")->check(CLI::Range(0, 1023))
        ->capture_default_str();
    app.add_option("--sim-priority", o.sim_priority,
                   "SCHED_FIFO priority of the virtual arm (run under chrt -f; 0 = SCHED_OTHER)")
        ->check(CLI::Range(0, 99))
        ->capture_default_str();
    app.add_option("--daemons", o.daemons,
                   "shared: one vdc-moduled hosts every module node on one real-time thread (each node with its "
                   "own socket in its own namespace); per-module: one vdc-moduled process per module")
        ->check(CLI::IsMember({"shared", "per-module"}))
        ->capture_default_str();
    app.add_option("--drives", o.drives,
                   "sim: each joint is the virtual arm's joint itself (SimulatedJoint); cia402: behind a simulated "
                   "CiA 402 drive (vdc-drive-sim on a vcan bus per module, Cia402Joint in the module host; needs "
                   "vcan, e.g. in User-Mode Linux: tools/uml/run-in-uml.sh)")
        ->check(CLI::IsMember({"sim", "cia402"}))
        ->capture_default_str();
    app.add_option("--bus", o.bus,
                   "eth: a veth/bridge bus, one network namespace per module and one for the master; can: one CAN "
                   "FD vcan bus in the root namespace for all of them (the protocol's CAN mapping; needs vcan, e.g. "
                   "in User-Mode Linux: tools/uml/run-in-uml.sh --can)")
        ->check(CLI::IsMember({"eth", "can"}))
        ->capture_default_str();
    app.add_option("--auth", o.auth,
                   "off: frames carry no authentication tag; required: vdc-hil makes a bus key for the run and gives "
                   "it to the master and every module, which then tag every frame and refuse untagged or forged ones "
                   "(docs/security.md)")
        ->check(CLI::IsMember({"off", "required"}))
        ->capture_default_str();
    app.add_option("--can-bitrate", o.can_bitrate,
                   "--bus can: the bit rates the master checks the cycle's budget against (vdc-master "
                   "--can-bitrate): ARB/DATA makes the vcan CAN FD (MTU 72, vdc-budget --bus canfd:ARB/DATA), RATE "
                   "alone classic CAN (MTU 16, vdc-budget --bus can:RATE)")
        ->capture_default_str();
    app.add_option("--host-cpu", o.host_cpu, "The shared module host's CPU (vdc-moduled --cpu; -1 = none)")
        ->check(CLI::Range(-1, 1023))
        ->capture_default_str();
    app.add_option("--host-spin-us", o.host_spin_us,
                   "The shared module host polls this long after each burst of frames before sleeping "
                   "(vdc-moduled --spin-us)")
        ->check(CLI::Range(0, 100000))
        ->capture_default_str();
    app.add_option("--sim-cpu", o.sim_cpu, "The virtual arm's CPU (taskset; -1 = none); by default the master's, so the module host has CPU 0 to itself")
        ->check(CLI::Range(-1, 1023))
        ->capture_default_str();
    app.add_flag("--keep-cpus-awake", o.keep_cpus_awake,
                 "Run a SCHED_IDLE busy loop on every CPU while the run lasts, so no vCPU halts (user-space "
                 "idle=poll): for qualification runs; the machine is then 100 % busy (docs/hil.md)");
    app.add_option("--floor-cycles", o.floor_cycles,
                   "Before the run, measure the bus floor (the cycle's frames with no work, same bridge, CPUs and "
                   "priorities) for this many cycles of each pattern; the report gives comm time as a ratio to it "
                   "(0 = skip)")
        ->check(CLI::Range(0, 1000000))
        ->capture_default_str();
    app.add_flag("--cyclictest", o.cyclictest,
                 "Run cyclictest beside the master (same SCHED_FIFO priority, CPU and period) and report the "
                 "master's wake-up p99 as a ratio to cyclictest's (the two share the CPU, so both are a little "
                 "later than alone)");
    app.add_option("--kill-module,--kill-daemon", kill_daemon,
                   "Fault injection: K@T kills module K T s after the arm is first enabled (repeatable): with "
                   "--daemons shared its node is closed inside the host (torque off, no more answers), with "
                   "per-module its daemon is SIGKILLed");
    app.add_option("--kill-master-at", kill_master_at,
                   "Fault injection: SIGKILL the master T s after the arm is first enabled; vdc-hil then watches the "
                   "arm until every module's torque is zero")
        ->check(CLI::NonNegativeNumber);
    app.add_option("--swap-module", swap_module,
                   "Fault injection, hot swap: K@T[:DELAY] (repeatable; DELAY default 1 s). Module K dies T s after "
                   "the arm is first enabled and a spare (serial <old>-r1, unconfigured, the same MAC) appears for "
                   "its chain position DELAY s later: with --daemons shared node K is closed in the host (SIGUSR2 K) "
                   "and replaced (SIGRTMIN K), with per-module its daemon is SIGKILLed and a fresh vdc-moduled "
                   "started with --serial <old>-r1. The summary's recovery[] times hold, brake, resume and tracking");
    app.add_option("--stall-module", stall_module,
                   "Fault injection, a stall: K@T:N (repeatable) SIGSTOPs module K's daemon T s after the arm is first "
                   "enabled and SIGCONTs it N periods of --rate later (N in 1..100000), from a SCHED_FIFO 90 thread; "
                   "with --daemons shared the one host process stops, so every module stalls at once. The summary's "
                   "fault_injection.stalls[] gives the stall as measured; docs/hil.md \"Stalls\" what the arm does");
    app.add_option("--stall-master", stall_master,
                   "Fault injection: T:N (repeatable) SIGSTOPs the master T s after the arm is first enabled and "
                   "SIGCONTs it N periods later");
    app.add_option("--spare-robot", o.spare_robot,
                   "The spares' descriptors: module K of this robot file (it must load and have module K); default "
                   "the run's robot. A spare whose kinematics or limits differ is refused by the master");
    app.add_option("--restart-master-at", restart_master_at,
                   "Fault injection: SIGKILL the master T s after the arm is first enabled and start a new vdc-master "
                   "at once for the rest of --duration (its own JSON and log); the daemons run on and the new master "
                   "takes the arm over (RESET of modules in fault). T in [0, --duration - 0.1]");
    app.add_option("--on-loss", o.on_loss,
                   "vdc-master --on-loss: hold (stop every module, keep cycling, re-admit a replacement) or stop "
                   "(end the run, exit 1); default: not passed, the master's own default (hold)");
    app.add_flag("--auto-resume", o.auto_resume,
                 "vdc-master --auto-resume: re-enable the arm as soon as a replacement is accepted (otherwise the "
                 "master waits for SIGUSR1)");
    app.add_option("--rogue", o.rogue,
                   "A station without the bus key on the bridge: namespace vdc<pid>-r with its own bridge port, and "
                   "`vdc-rogue ARGS --interface vdcbus0 --json rogue.json --module-mac K=MAC...` in it, started after "
                   "the master (ARGS split at blanks, e.g. \"--attack all --start-after 0.5 --duration 2\"; see "
                   "vdc-rogue --help). Its report is the summary's \"rogue\"; --bus eth only (docs/hil.md)");
    app.add_flag("--rogue-learning", o.rogue_learning,
                 "The bridge learns source MACs on the rogue's port (default: not, so a frame the rogue sends with "
                 "the master's or a module's MAC does not divert that station's unicast frames to it)");
    app.add_option("--impair", o.impair,
                   "Impair a link (repeatable): TARGET:SPEC, TARGET m (the master's link), kK (module K's) or all; "
                   "SPEC vdc-impair's, e.g. k3:drop=5%, m:delay=200us,jitter=100us, all:dup=1%, k2:corrupt=0.1% "
                   "(vdc-impair --help). A vdc-impair forwarder on each such link, seeded from --seed; the "
                   "summary's \"impairments\" has its counters; --bus eth only (docs/hil.md)");
    app.add_option("--sample-every", o.sample_every_s,
                   "Soak: sample the RSS of every process and the master's lost replies every S seconds from the "
                   "arm's enable, in [0.1, 3600] (default: 60 for --duration over 600 s, else 1); the summary's "
                   "\"soak\" (docs/hil.md)")
        ->check(CLI::Range(0.1, 3600.0));
    app.add_flag("--soak-check", o.soak_check,
                 "Soak: fail the run (exit 1) if a real-time loop allocated, an RSS grew by more than 1 MiB or the "
                 "lost replies per minute rise, and print the soak table (./vdcbus soak)");
    app.add_flag("--quiet", o.quiet, "No progress messages and no human summary");
    // Bad command line: exit 2, as every other check of vdc-hil's input (docs/hil.md).
    vdc::support::add_version_flag(app, "vdc-hil");
    if (const auto rc = vdc::support::parse_command_line(app, argc, argv)) return *rc;
    vdc::support::make_program_logger("vdc-hil");

    const int n = o.modules > 0 ? static_cast<int>(o.modules) : 64;
    try {
        for (const auto& k : kill_daemon) o.kill_modules.push_back(vdc::hil::parse_module_kill(k, n));
        for (const auto& w : swap_module) o.swap_modules.push_back(vdc::hil::parse_module_swap(w, n));
        for (const auto& s : stall_module) o.stalls.push_back(vdc::hil::parse_module_stall(s, n));
        for (const auto& s : stall_master) o.stalls.push_back(vdc::hil::parse_master_stall(s));
        vdc::hil::plan_impairments(o.impair, n);  // the syntax now; the links again once the robot is read
    } catch (const std::exception& e) {
        spdlog::error("{}", e.what());
        return 2;
    }
    if (kill_master_at >= 0.0) o.kill_master_at_s = kill_master_at;
    if (!o.on_loss.empty() && o.on_loss != "hold" && o.on_loss != "stop") {
        spdlog::error("--on-loss {}: allowed: hold, stop", o.on_loss);
        return 2;
    }
    o.restart_master_at_s = restart_master_at;

    vdc::support::on_stop_signals(on_signal);
    ::signal(SIGPIPE, SIG_IGN);
    return vdc::hil::run_hil(o, g_signal);
}
