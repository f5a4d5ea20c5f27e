// One hardware-in-the-loop run: bus, virtual arm, daemons, master, supervision, fault
// injection, collection of the JSON reports and teardown (docs/hil.md).
#pragma once
#include <atomic>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "fault_plan.hpp"
#include "stall.hpp"
#include "vdcbus/protocol/config.hpp"

namespace vdc::hil {

struct HilOptions {
    std::string robot_file;   // --robot (exclusive with modules)
    std::size_t modules = 0;  // --modules N: N copies of base_robot's first module
    std::string base_robot;   // the file replicated by --modules (default robots/demo6.yaml)
    double rate_hz = 1000.0;
    double duration_s = 10.0;
    std::string profile{vdc::proto::to_string(vdc::proto::Profile::compact16)};
    std::string controller = "vdc";
    std::string trajectory = "standard";
    std::string status_socket;  // passed on as vdc-master --status-socket (docs/master.md, "Live status")
    double perturb = 0.0;
    std::uint64_t seed = 1;
    std::string plant = "ideal";  // vdc-sim-arm --plant ideal|realistic (docs/sim-arm.md)
    std::string clock = "realtime";
    std::string json_file, plot_file, keep_logs;
    std::string bridge = "vdcbr0";
    std::string bin_dir;  // where vdc-sim-arm, vdc-moduled, vdc-master are
    double startup_timeout_s = 30.0;
    // The programs' own defaults (vdc-master --hold-cycles, vdc-moduled --watchdog-periods).
    int hold_cycles = 50;
    int watchdog_periods = 50;
    int master_priority = 80;
    // Master above the daemons, daemons above the arm: a frame for the master is handled at
    // once, and the arm (≈91 µs of RK4 per step for 12 modules) never delays a reply. Measured
    // on 12 modules, 10 s: lost replies 1180 → 345, missed deadlines 37 → 5 against 80/80/90.
    int daemon_priority = 70;  // the module side's --priority (the host, or each daemon)
    // shared: one vdc-moduled hosts every module node (one RT thread, one wait over all the
    // sockets, each opened in its module's namespace); per-module: one vdc-moduled process per
    // module, as on real hardware with one computer per module.
    std::string daemons = "shared";
    // sim: each module's joint is SimulatedJoint on the arm's segment; cia402: a simulated
    // CiA 402 drive on a vcan bus per module in between (drives.hpp; needs vcan: UML).
    std::string drives = "sim";
    // eth: the veth/bridge bus, one namespace per station; can: one vcan in the root namespace
    // for the master and every module (needs vcan: UML), the arm's identifiers and segmentation
    // of docs/protocol.md section 6. can_bitrate is the bus the master checks its budget against
    // (a vcan has no bit rate of its own): ARB/DATA a CAN FD vcan (MTU 72), RATE a classic one (16).
    std::string bus = "eth";
    // off: no tags; required: vdc-hil makes a bus key for the run (bus.key in the work
    // directory, mode 0600) and gives it to the master and every module (docs/security.md).
    std::string auth = "off";
    std::string can_bitrate = "1M/5M";
    int host_cpu = 0;     // the shared host's CPU (vdc-moduled --cpu); -1 = none
    // vdc-moduled --spin-us of the shared host. 600: the host polls from a burst until the next
    // phase (B ≈ 100-200 µs after A, D after C) and sleeps only between cycles; 12 modules, 30 s:
    // comm p50/p99 300/519-813 µs sleeping, 256/468 at 300 µs, 209/328 at 600 (docs/results.md).
    int host_spin_us = 600;
    // The arm's CPU (taskset; -1 = none). 1, with the master: CPU 0 is then the module host's
    // alone, and the host's polling plus the arm's steps cannot add up to the kernel's real-time
    // bandwidth limit on one CPU (a 12-module run stopped on a 50 ms stall with the arm free).
    int sim_cpu = 1;
    // A SCHED_IDLE busy loop per CPU while the run lasts (user-space idle=poll): a vCPU that
    // never halts wakes at once. For qualification runs: it keeps the machine 100 % busy.
    bool keep_cpus_awake = false;
    // Before the run, on the same bus and CPUs, with nothing else started: the floor of the
    // cycle's message pattern with no work (floor.hpp), this many cycles of each pattern; the
    // report gives comm time as a ratio to it. 0 = skip.
    std::size_t floor_cycles = 1000;
    // cyclictest alongside the master at its priority, CPU and period (cyclictest.hpp): the
    // report gives the master's wake-up p99 as a ratio to it. Off by default: the two
    // SCHED_FIFO threads share a CPU and wake at the same period, so each delays the other.
    bool cyclictest = false;
    int master_cpu = 1;
    // vdc-master --wait. Not spin, though it is faster (12 modules, 30 s, 2 runs each: comm
    // p50/p99 213-224/292-360 µs against 277-283/420-466): the spinning master then counts as
    // lost a few replies that a capture of the bridge shows in time (tests/dump
    // hil_capture_test failed 5 of 5 runs with spin), and a master-side delay must never be
    // blamed on a module.
    std::string master_wait = "sleep";
    // Daemons receive through a PACKET_RX_RING (64); the master too (256) when it spins: a
    // sleeping master is faster with recvmsg (vdc-master --rx-ring, docs/master.md).
    bool rx_ring = true;
    int sim_priority = 60;  // SCHED_FIFO of the virtual arm via chrt; 0 = SCHED_OTHER
    std::vector<ModuleKill> kill_modules;  // --kill-module (and its older name --kill-daemon)
    std::optional<double> kill_master_at_s;
    // Hot swaps: module K dies at T and a spare (serial <old>-r1, unconfigured, same MAC) takes
    // its place DELAY later; the master holds the arm and re-admits it (docs/hil.md, "Recovery").
    std::vector<ModuleSwap> swap_modules;
    // SIGSTOP, then SIGCONT N periods later: a module's daemon (with --daemons shared, the one
    // host process) or the master (module 0) (stall.hpp).
    std::vector<Stall> stalls;
    std::string spare_robot;  // the spare's descriptor file (default: the run's robot file)
    // SIGKILL the master at T and start a new one at once for the rest of --duration; the
    // daemons are not restarted.
    std::optional<double> restart_master_at_s;
    // vdc-master --on-loss (empty: not passed, the master's default) and --auto-resume.
    std::string on_loss;
    bool auto_resume = false;
    // --rogue "ARGS": vdc-rogue ARGS in its own namespace on the bridge, started after the master
    // (rogue.hpp); rogue_learning: the bridge learns source MACs on its port, as on the others.
    std::string rogue;
    bool rogue_learning = false;
    // --impair TARGET:SPEC (repeatable): a vdc-impair forwarder on each target's link (impair.hpp).
    std::vector<std::string> impair;
    bool quiet = false;
    // The soak sampler (soak.hpp): RSS of every process every this many seconds from the arm's
    // enable; 0 = 60 s for runs over 10 minutes, else 1 s. soak_check: apply the soak bounds
    // (a run that breaks one fails, exit 1) and print the soak table.
    double sample_every_s = 0.0;
    bool soak_check = false;
};

// The source tree's robots/demo6.yaml.
std::string default_base_robot();

// Runs; returns the process exit code (0 ok, 1 runtime failure, 2 bad input, 128+sig when
// interrupted). `stop_signal` is set (to the signal number) by vdc-hil's SIGINT/SIGTERM handler.
int run_hil(const HilOptions& options, const std::atomic<int>& stop_signal);

}  // namespace vdc::hil
