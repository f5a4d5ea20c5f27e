// vdc-master: the real-time master of a VDC-controlled modular arm (docs/master.md).
#include <CLI/CLI.hpp>
#include <atomic>
#include <csignal>
#include <fstream>
#include <spdlog/spdlog.h>

#include "vdcbus/drivers/bus_spec.hpp"
#include "vdcbus/drivers/can_bitrate.hpp"
#include "vdcbus/drivers/can_message_transport.hpp"
#include "vdcbus/drivers/eth_transport.hpp"
#include "vdcbus/master/bus_budget.hpp"
#include "vdcbus/master/master_run.hpp"
#include "vdcbus/robot/key_file.hpp"
#include "vdcbus/robot/robot_file.hpp"
#include "vdcbus/support/command_line.hpp"
#include "vdcbus/support/program_log.hpp"

using namespace vdc;
using namespace vdc::master;

namespace {
std::atomic<int> g_interrupt{0};
std::atomic<int> g_resume{0};
extern "C" void on_signal(int sig) { g_interrupt.store(sig); }
extern "C" void on_resume(int) { g_resume.fetch_add(1); }

// A number the kernel keeps in /sys/class/net/IFACE/ (speed, mtu); 0 when it reports none.
long sysfs_number(const std::string& interface, const char* file) {
    std::ifstream f("/sys/class/net/" + interface + "/" + file);
    long v = 0;
    return f >> v && v > 0 ? v : 0;
}

// The bus the budget is checked against: Ethernet at the link speed; CAN FD (an interface of
// MTU 72) or classic CAN at the bit rates the kernel has set, or --can-bitrate. nullopt when
// neither says: `why` then says what is missing (the check is skipped with a warning), and
// `bad_usage` is set when it is a --can-bitrate the bus cannot have.
std::optional<proto::Bus> budget_bus(const drv::BusSpec& bus, double link_mbit, const std::string& can_bitrate,
                                     std::string& why, bool& bad_usage) {
    if (bus.kind == drv::BusKind::eth) {
        const double mbit = link_mbit > 0.0 ? link_mbit : static_cast<double>(sysfs_number(bus.interface, "speed"));
        if (mbit > 0.0) return proto::Bus{proto::BusKind::eth, mbit * 1e6, mbit * 1e6};
        why = bus.interface + ": the kernel reports no link speed (give --link-speed MBIT)";
        return std::nullopt;
    }
    const long mtu = sysfs_number(bus.interface, "mtu");
    if (mtu == 0) {
        why = bus.interface + ": no such interface";
        return std::nullopt;
    }
    const bool fd = mtu == 72;
    std::string text = can_bitrate;
    if (text.empty()) {
        if (const auto k = drv::read_can_bitrates(bus.interface))
            text = std::to_string(k->arbitration) + (fd ? "/" + std::to_string(k->data ? k->data : k->arbitration) : "");
    } else if (fd && text.find('/') == std::string::npos) {
        text += "/" + text;  // no bit-rate switch: the data phase at the nominal rate
    }
    if (text.empty()) {
        why = bus.interface + ": the kernel reports no CAN bit rates (a virtual interface?): give --can-bitrate " +
              (fd ? "ARB/DATA, e.g. 1M/5M" : "RATE, e.g. 1M");
        return std::nullopt;
    }
    const auto b = proto::parse_bus((fd ? "canfd:" : "can:") + text);
    if (!b.ok()) {
        bad_usage = true;
        why = "--can-bitrate " + can_bitrate + ": allowed " +
              (fd ? "ARB/DATA for CAN FD (ARB <= 1M, ARB <= DATA <= 12M, e.g. 1M/5M)" : "RATE <= 1M for classic CAN");
        return std::nullopt;
    }
    return b.value;
}
}  // namespace

int main(int argc, char** argv) {
    CLI::App app{"vdc-master: discovers the modules on a raw-Ethernet or CAN bus, configures them and runs the VDC "
                 "control loop (SCHED_FIFO, absolute deadlines). A lost or faulted module holds the arm (every module "
                 "stopped, brakes on, the bus kept alive) until it or a fitting spare answers again; then the arm "
                 "resumes with --auto-resume or on SIGUSR1 (--on-loss stop ends the run instead). Exit codes: 0 ok "
                 "(the run ended with the arm running), 1 runtime failure (arm stopped, or still held at the end), "
                 "2 bad command line or config. See docs/master.md."};
    MasterOptions o;
    std::string wait = "sleep";
    std::string auth, auth_key;
    std::string bus_text, interface, can_bitrate, robot_file, profile = "compact16", controller = "vdc", trajectory = "standard",
                interpolation = "cubic";
    auto* bus_opt = app.add_option("--bus", bus_text,
                                   "the bus: eth:IFACE (raw Ethernet, e.g. eth:vdcbus0) or can:IFACE (SocketCAN: CAN FD "
                                   "on an interface of MTU 72, classic CAN on MTU 16; docs/protocol.md section 6)");
    auto* if_opt = app.add_option("--interface", interface, "the same as --bus eth:IFACE");
    bus_opt->excludes(if_opt);
    app.add_option("--auth", auth,
                   "off: frames carry no tag; required: every frame is tagged with the bus key and every frame "
                   "received must carry its sender's valid tag (default: required when --auth-key is given, else "
                   "off; docs/security.md)")
        ->check(CLI::IsMember({"off", "required"}));
    app.add_option("--auth-key", auth_key,
                   "the bus key file (YAML key_id and key; mode 0600, owned by the user running the master)");
    app.add_option("--can-bitrate", can_bitrate,
                   "CAN bit rates for the bus budget check, ARB/DATA for CAN FD (1M/5M) or RATE for classic CAN "
                   "(500k): default what the kernel has set on the interface (a vcan has none)");
    double link_speed_mbit = 0.0;
    app.add_option("--link-speed", link_speed_mbit,
                   "the bus's line rate in Mbit/s for the bus budget check (default: what the kernel reports in "
                   "/sys/class/net/IFACE/speed; give it where that is not the real bus: a VM's virtual NIC, veth)")
        ->check(CLI::Range(1.0, 400000.0));
    app.add_option("--robot", robot_file,
                   "robot file: module order, exact descriptor check, gravity, base mount, protocol scales, lambda");
    app.add_option("--modules", o.expected_modules, "number of modules to wait for in discovery (default: the robot file's)");
    app.add_option("--rate", o.rate_hz, "control rate, Hz")->required()->check(CLI::Range(1.0, 100000.0));
    app.add_option("--duration", o.duration_s, "run time, s")->required()->check(CLI::NonNegativeNumber);
    app.add_option("--profile", profile, "wire profile")
        ->check(CLI::IsMember(std::vector<std::string>(proto::kProfileNames.begin(), proto::kProfileNames.end())))
        ->capture_default_str();
    app.add_option("--controller", controller,
                   "vdc: distributed law (modules run Steps 4, 8); ctc: centralised computed torque; pid: independent "
                   "joint PID (ctc and pid need modules in --controller torque)")
        ->check(CLI::IsMember({"vdc", "ctc", "pid"}))
        ->capture_default_str();
    app.add_option("--trajectory", trajectory,
                   "standard | hold | sine | quintic | csv:FILE | stream:SOCKET (docs/trajectories.md; stream: "
                   "set-points from a client on the Unix-domain socket SOCKET, docs/streaming.md)")
        ->capture_default_str();
    app.add_option("--priority", o.priority, "SCHED_FIFO priority (0 = SCHED_OTHER)")->check(CLI::Range(0, 99))->capture_default_str();
    app.add_option("--cpu", o.cpu, "pin the real-time thread to this CPU (-1 = no pinning)")->capture_default_str();
    app.add_flag("!--no-mlock", o.lock_memory, "do not mlockall");
    app.add_option("--wait", wait,
                   "how the cycle waits for replies: sleep (ppoll, a wake-up per reply) or spin (poll without "
                   "sleeping until the phase deadline, like SOEM: no wake-ups, the CPU stays busy for the "
                   "communication window; for a master pinned to its own CPU)")
        ->check(CLI::IsMember({"sleep", "spin"}))
        ->capture_default_str();
    app.add_option("--rx-ring", o.rx_ring_frames,
                   "receive through a PACKET_RX_RING of this many frames (0 = recvmsg). The ring saves a system "
                   "call per reply but pays only with --wait spin (e.g. 256): a sleeping master empties it "
                   "faster than replies come and sleeps again mid-burst (docs/master.md)")
        ->check(CLI::Range(0, 4096))
        ->capture_default_str();
    app.add_option("--hold-cycles", o.hold_cycles,
                   "a missing reply's last value is held for at most this many consecutive cycles, then the arm is stopped")
        ->capture_default_str();
    app.add_option("--a-deadline", o.a_deadline_fraction, "A replies are due by wake-up + this fraction of the period")
        ->capture_default_str();
    app.add_option("--c-deadline", o.c_deadline_fraction, "C replies are due by wake-up + this fraction of the period")
        ->capture_default_str();
    app.add_option("--json", o.json, "write the run summary (JSON) here at exit");
    app.add_option("--cycle-log", o.log_csv, "write the per-cycle log (CSV, docs/master.md) here");
    app.add_option("--status-socket", o.status_socket,
                   "answer live status queries on this Unix socket (vdc-ctl status; docs/master.md, \"Live status\")");
    std::string message_log;
    app.add_option("--log", message_log, "also write the messages to this file (with time stamps)");
    app.add_option("--discovery-window", o.discovery_window_s, "seconds to collect discovery replies per attempt")->capture_default_str();
    app.add_option("--discovery-attempts", o.discovery_attempts, "discovery broadcasts until the expected count answered")->capture_default_str();
    app.add_option("--management-timeout", o.management_timeout_s, "seconds to wait for each management reply")->capture_default_str();
    app.add_option("--velocity-cutoff", o.velocity_cutoff_hz, "compact16: low-pass corner of the re-created q̇, Hz")->capture_default_str();
    app.add_option("--standard-amplitude", o.trajectory.standard_amplitude, "standard: A before the min(1, 6/n)² scaling, rad")->capture_default_str();
    app.add_option("--standard-frequency", o.trajectory.standard_frequency, "standard: f of joint 1, Hz")->capture_default_str();
    app.add_option("--standard-frequency-step", o.trajectory.standard_frequency_step, "standard: f increase per joint, Hz")->capture_default_str();
    app.add_option("--sine-amplitude", o.trajectory.sine_amplitude, "sine: amplitude, rad")->capture_default_str();
    app.add_option("--sine-frequency", o.trajectory.sine_frequency, "sine: frequency, Hz")->capture_default_str();
    app.add_option("--sine-ramp", o.trajectory.sine_ramp_s, "sine: quintic amplitude ramp, s")->capture_default_str();
    app.add_option("--quintic-delta", o.trajectory.quintic_delta, "quintic: move every joint by this much, rad")->capture_default_str();
    app.add_option("--quintic-duration", o.trajectory.quintic_duration_s, "quintic: move time, s")->capture_default_str();
    app.add_option("--csv-interpolation", interpolation, "csv: linear | cubic (natural spline)")
        ->check(CLI::IsMember({"linear", "cubic"}))->capture_default_str();
    app.add_option("--csv-approach", o.trajectory.csv_approach_s, "csv: quintic move from the start position to the first row, s")->capture_default_str();
    app.add_option("--stream-timeout", o.trajectory.stream.timeout_s,
                   "stream: no set-point taken for this long, the arm decelerates to rest and holds, s")
        ->capture_default_str();
    app.add_option("--stream-max-step", o.trajectory.stream.max_step,
                   "stream: a set-point may move q_d by at most this much from the master's extrapolation, rad")
        ->capture_default_str();
    app.add_option("--stream-max-velocity-step", o.trajectory.stream.max_velocity_step,
                   "stream: ... and its velocity by at most this much, rad/s")
        ->capture_default_str();
    app.add_option("--stream-max-acceleration", o.trajectory.stream.max_acceleration,
                   "stream: largest |qdd| of a set-point and the deceleration of the stop on a timeout, rad/s^2")
        ->capture_default_str();
    app.add_option("--pid-kp", o.pid.kp, "pid: Kp, N·m/rad")->capture_default_str();
    app.add_option("--pid-ki", o.pid.ki, "pid: Ki, N·m/(rad·s)")->capture_default_str();
    app.add_option("--pid-kd", o.pid.kd, "pid: Kd, N·m·s/rad")->capture_default_str();
    app.add_option("--ctc-kp", o.ctc.kp, "ctc: Kp, 1/s²")->capture_default_str();
    app.add_option("--ctc-kd", o.ctc.kd, "ctc: Kd, 1/s")->capture_default_str();
    app.add_flag("!--no-console-statistics", o.console_statistics, "no once-a-second statistics line");
    std::string on_loss = "hold";
    app.add_option("--on-loss", on_loss,
                   "a lost or faulted module: hold = hold the arm and wait for it or a spare (docs/master.md "
                   "\"Recovery\"); stop = stop the arm and exit 1")
        ->check(CLI::IsMember({"hold", "stop"}))
        ->capture_default_str();
    app.add_flag("--auto-resume", o.auto_resume,
                 "resume a held arm as soon as every position has an accepted module (default: wait for SIGUSR1)");
    app.add_option("--resume-ramp", o.resume_ramp_s,
                   "after a resume, the trajectory restarts at the measured pose, time-warped over this long so "
                   "that it starts at rest, s")
        ->check(CLI::Range(0.0, 60.0))
        ->capture_default_str();
    vdc::support::add_version_flag(app, "vdc-master");
    if (const auto rc = vdc::support::parse_command_line(app, argc, argv)) return *rc;
    if (!support::open_program_log("vdc-master", message_log)) return 2;
    if (bus_text.empty() && interface.empty()) {
        spdlog::error("the bus is required: --bus eth:IFACE|can:IFACE (or --interface IFACE)");
        return 2;
    }
    std::string why;
    const std::optional<drv::BusSpec> bus = drv::parse_bus_spec(bus_text.empty() ? "eth:" + interface : bus_text, why);
    if (!bus) {
        spdlog::error("--bus {}", why);
        return 2;
    }
    o.bus = bus->kind;
    try {
        o.wait_mode = wait == "spin" ? drv::WaitMode::spin : drv::WaitMode::sleep;
        o.on_loss = on_loss == "stop" ? OnLoss::stop : OnLoss::hold;
        o.profile = *proto::parse_profile(profile);  // checked by CLI11 above
        o.controller = controller == "ctc" ? Controller::ctc : controller == "pid" ? Controller::pid : Controller::vdc;
        o.trajectory.interpolation = interpolation == "linear" ? Interpolation::linear : Interpolation::cubic;
        if (trajectory == "standard") o.trajectory.kind = TrajectoryKind::standard;
        else if (trajectory == "hold") o.trajectory.kind = TrajectoryKind::hold;
        else if (trajectory == "sine") o.trajectory.kind = TrajectoryKind::sine;
        else if (trajectory == "quintic") o.trajectory.kind = TrajectoryKind::quintic;
        else if (trajectory.rfind("csv:", 0) == 0) {
            o.trajectory.kind = TrajectoryKind::csv;
            o.trajectory.table = load_trajectory_csv(trajectory.substr(4));
        } else if (trajectory.rfind("stream:", 0) == 0 && trajectory.size() > 7) {
            o.trajectory.kind = TrajectoryKind::stream;
            o.trajectory.stream.socket = trajectory.substr(7);
        } else {
            spdlog::error("--trajectory '{}': allowed standard, hold, sine, quintic, csv:FILE, stream:SOCKET", trajectory);
            return 2;
        }
        if (!robot_file.empty()) o.robot = load_robot_file(robot_file);
        if (auth.empty()) auth = auth_key.empty() ? "off" : "required";
        if (auth == "required" && auth_key.empty()) {
            spdlog::error("--auth required needs the bus key: --auth-key FILE (docs/security.md)");
            return 2;
        }
        if (auth == "required") {
            o.auth = load_bus_key(auth_key);
            o.session_nonce = random_nonce();  // this run's half of the session keys
            spdlog::info("auth required: bus key id {}, fingerprint {} ({})", o.auth->id, key_fingerprint(*o.auth),
                         auth_key);
        }
    } catch (const std::exception& e) {
        spdlog::error("{}", e.what());
        return 2;
    }
    // SIGINT/SIGTERM: finish the current cycle, STOP every module, write the summary, exit 1.
    o.interrupt = &g_interrupt;
    struct sigaction sa {};
    sa.sa_handler = on_signal;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, nullptr);
    sigaction(SIGTERM, &sa, nullptr);
    // SIGUSR1: the operator resumes a held arm (acted on once every position is filled).
    o.resume = &g_resume;
    struct sigaction su {};
    su.sa_handler = on_resume;
    sigemptyset(&su.sa_mask);
    su.sa_flags = SA_RESTART;
    sigaction(SIGUSR1, &su, nullptr);
    // The bus budget, before the bus is opened: a rate the bus cannot carry is refused (exit 2)
    // with the numbers, instead of running with replies lost in every cycle.
    const std::size_t modules = o.expected_modules > 0 ? o.expected_modules : o.robot ? o.robot->modules.size() : 0;
    bool bad_bitrate = false;
    const std::optional<proto::Bus> budget = budget_bus(*bus, link_speed_mbit, can_bitrate, why, bad_bitrate);
    if (bad_bitrate) {
        spdlog::error("{}", why);
        return 2;
    }
    if (modules == 0) {
        spdlog::info("no module count before discovery (no --robot, no --modules): the bus budget is not checked");
    } else if (!budget) {
        spdlog::warn("the bus budget is not checked: {}", why);
    } else if (const auto no = master::bus_cannot_carry(*budget, o.profile, modules, o.rate_hz, o.a_deadline_fraction,
                                                        o.c_deadline_fraction)) {
        const bool told = bus->kind == drv::BusKind::eth ? link_speed_mbit > 0.0 : !can_bitrate.empty();
        spdlog::error("the bus cannot carry this cycle: {}{}", *no,
                      told ? "" : " (the rates are what the kernel reports for " + bus->interface + "; " +
                                      (bus->kind == drv::BusKind::eth ? "--link-speed" : "--can-bitrate") +
                                      " sets the real ones)");
        return 2;
    }
    try {
        if (bus->kind == drv::BusKind::can) {
            // The master's station: the 4 functions modules send on (docs/protocol.md §6.3).
            const auto can = drv::open_can_station(bus->interface, drv::kCanMasterStation);
            o.identity = drv::station_bytes(can->local_address());
            spdlog::info("bus {}: {}", drv::to_string(*bus), can->mode() == proto::CanMode::fd ? "CAN FD" : "classic CAN");
            return run_master(o, *can, drv::Address{{}, proto::kCanNodeAll});
        }
        const proto::ProtocolConfig pc = o.robot ? o.robot->protocol : proto::ProtocolConfig{};
        drv::EthConfig ec;
        ec.interface = bus->interface;
        ec.ethertype = pc.ethertype;
        ec.group = pc.group_mac;
        ec.rx_ring_frames = o.rx_ring_frames;
        drv::EthTransport eth(ec);
        o.identity = drv::station_bytes(eth.local_address());
        return run_master(o, eth, drv::Address{pc.group_mac, 0});
    } catch (const drv::TransportError& e) {
        spdlog::error("{}", e.what());
        return 1;
    }
}
