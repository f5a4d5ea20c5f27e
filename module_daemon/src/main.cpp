// vdc-moduled: the I/O edge around ModuleNode. Owns the raw-Ethernet transport (the bus
// group and EtherType of docs/protocol.md §2), the real-time thread (receive with the
// watchdog's expiry as deadline → ModuleNode → send the replies), the joint hardware
// (SimulatedJoint for `--joint sim:NAME`), the non-RT logger (the main thread: drains the
// transition ring and prints with spdlog) and the exit diagnostics (--json).
// Exit codes: 0 ok (also after SIGINT/SIGTERM), 1 runtime failure, 2 bad command line/config.
#include <pthread.h>
#include <signal.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <atomic>
#include <cstdio>
#include <cstring>
#include <memory>
#include <spdlog/sinks/basic_file_sink.h>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>
#include <string>
#include <thread>

#include "vdcbus/drivers/eth_transport.hpp"
#include "vdcbus/drivers/simulated_joint.hpp"
#include "vdcbus/module_daemon/descriptor_identity.hpp"
#include "vdcbus/module_daemon/module_node.hpp"
#include "vdcbus/protocol/ethernet.hpp"
#include "vdcbus/robot/robot_file.hpp"
#include "vdcbus/rt/realtime.hpp"
#include "vdcbus/rt/spsc_ring.hpp"

namespace {

using namespace vdc;
using namespace vdc::moduled;

constexpr std::int64_t kMaxWaitNs = 20'000'000;  // poll the stop flag at least every 20 ms

struct Options {
    std::string interface, robot, joint, controller = "vdc", serial, log, json;
    unsigned module = 0;
    unsigned watchdog_periods = 3;
    int priority = 80;
    int cpu = -1;
    std::size_t rx_ring_frames = 64;  // a B split over frames plus management: far below 64
};

const char* profile_name(proto::Profile p) { return p == proto::Profile::full32 ? "full32" : "compact16"; }

using proto::fault_text;

void log_transition(const TransitionRecord& r) {
    if (r.result == proto::ReportResult::accepted)
        spdlog::info("state {} -> {} on {} (cycle {}, faults {})", to_string(r.from), to_string(r.to),
                     to_string(r.event), r.cycle, fault_text(r.fault_bits));
    else
        spdlog::warn("refused {} in state {} ({}; cycle {})", to_string(r.event), to_string(r.from),
                     r.result == proto::ReportResult::rejected_invalid ? "invalid value" : "not allowed in this state",
                     r.cycle);
}

void log_diagnostics(const NodeDiagnostics& d) {
    const auto& c = d.counters;
    spdlog::info(
        "diagnostics: state {} faults {} address {} session {} cycle {} profile {} rate {} Hz | q {:.6f} qd {:.6f} "
        "tau {:.4f} | A {} B {} C {} D {} torque {} | crc {} decode {} session {} stale {} d_without_b {} "
        "clamped {} watchdog {} limits {} hw {}",
        to_string(d.state), fault_text(d.fault_bits), d.address, d.session, d.cycle, profile_name(d.profile),
        d.rate_hz, d.joint_position, d.joint_velocity, d.last_torque, c.a_requests, c.b_received, c.c_replies,
        c.d_received, c.torque_commands, c.crc_errors, c.decode_errors, c.wrong_session, c.stale_cycle,
        c.d_without_b, c.torque_clamped, c.watchdog_trips, c.limit_trips, c.hardware_faults);
    spdlog::info("estimates: joint [I_m k_c k_v c] = [{:.6g} {:.6g} {:.6g} {:.6g}], link masses {:.6g} / {:.6g}",
                 d.joint_estimate[0], d.joint_estimate[1], d.joint_estimate[2], d.joint_estimate[3],
                 d.proximal_estimate[0], d.distal_estimate[0]);
}

template <std::size_t N>
void json_array(std::FILE* f, const std::array<double, N>& a) {
    std::fputc('[', f);
    for (std::size_t i = 0; i < N; ++i) std::fprintf(f, "%s%.17g", i ? ", " : "", a[i]);
    std::fputc(']', f);
}

bool write_json(const std::string& path, const std::string& name, const Options& o, const NodeDiagnostics& d,
                const drv::Counters& t, const rt::RealtimeReport& rep, std::uint64_t log_dropped) {
    std::FILE* f = std::fopen(path.c_str(), "w");
    if (f == nullptr) return false;
    const auto& c = d.counters;
    std::fprintf(f, "{\n  \"module\": \"%s\",\n  \"module_index\": %u,\n  \"controller\": \"%s\",\n", name.c_str(),
                 o.module, o.controller.c_str());
    std::fprintf(f, "  \"state\": \"%s\",\n  \"fault_bits\": %u,\n  \"faults\": \"%s\",\n", to_string(d.state),
                 d.fault_bits, fault_text(d.fault_bits).c_str());
    std::fprintf(f, "  \"address\": %u,\n  \"session\": %u,\n  \"cycle\": %u,\n  \"profile\": \"%s\",\n"
                    "  \"rate_hz\": %u,\n  \"watchdog_periods\": %u,\n",
                 d.address, d.session, d.cycle, profile_name(d.profile), d.rate_hz, o.watchdog_periods);
    std::fprintf(f, "  \"joint\": {\"position\": %.17g, \"velocity\": %.17g, \"last_torque\": %.17g},\n",
                 d.joint_position, d.joint_velocity, d.last_torque);
    std::fprintf(f,
                 "  \"counters\": {\"frames\": %lu, \"a_requests\": %lu, \"a_replies\": %lu, \"b_received\": %lu, "
                 "\"c_replies\": %lu, \"b_ignored_torque_mode\": %lu, \"d_received\": %lu, \"d_without_b\": %lu, "
                 "\"torque_commands\": %lu, \"torque_clamped\": %lu, \"encoder_saturated\": %lu, "
                 "\"crc_errors\": %lu, \"decode_errors\": %lu, \"wrong_session\": %lu, \"stale_cycle\": %lu, "
                 "\"not_addressed\": %lu, \"ignored_in_state\": %lu, \"watchdog_trips\": %lu, \"limit_trips\": %lu, "
                 "\"hardware_faults\": %lu, \"hardware_refusals\": %lu, \"joint_read_failures\": %lu, "
                 "\"missed_command_reports\": %lu, \"management_rejected\": %lu, \"replies_dropped\": %lu},\n",
                 c.frames, c.a_requests, c.a_replies, c.b_received, c.c_replies, c.b_ignored_torque_mode,
                 c.d_received, c.d_without_b, c.torque_commands, c.torque_clamped, c.encoder_saturated,
                 c.crc_errors, c.decode_errors, c.wrong_session, c.stale_cycle, c.not_addressed,
                 c.ignored_in_state, c.watchdog_trips, c.limit_trips, c.hardware_faults, c.hardware_refusals,
                 c.joint_read_failures, c.missed_command_reports, c.management_rejected, c.replies_dropped);
    std::fprintf(f, "  \"estimates\": {\"proximal\": ");
    json_array(f, d.proximal_estimate);
    std::fprintf(f, ", \"distal\": ");
    json_array(f, d.distal_estimate);
    std::fprintf(f, ", \"joint\": ");
    json_array(f, d.joint_estimate);
    std::fprintf(f, "},\n");
    std::fprintf(f,
                 "  \"transport\": {\"sent\": %lu, \"received\": %lu, \"filtered\": %lu, \"timed_out\": %lu, "
                 "\"rx_queue_overflows\": %lu, \"send_errors\": %lu, \"truncated\": %lu},\n",
                 t.sent, t.received, t.filtered, t.timed_out, t.rx_queue_overflows, t.send_errors, t.truncated);
    std::fprintf(f, "  \"realtime\": {\"memory_locked\": %s, \"fifo\": %s, \"pinned\": %s},\n",
                 rep.memory_locked ? "true" : "false", rep.fifo ? "true" : "false", rep.pinned ? "true" : "false");
    std::fprintf(f, "  \"log_records_dropped\": %lu\n}\n", log_dropped);
    return std::fclose(f) == 0;
}

}  // namespace

int main(int argc, char** argv) {
    Options o;
    CLI::App app{
        "vdc-moduled: one module of a VDC arm (seed Steps 4 and 8). Answers discovery, descriptor reads,\n"
        "CONFIGURE and state commands; each cycle answers A, runs Step 4 on B and answers C, runs Step 8 on D\n"
        "and commands the joint torque. Safety: watchdog, limits from its descriptor, no torque before enabled.\n"
        "SIGUSR1 logs the diagnostics; SIGINT/SIGTERM: torque off, brake on, exit 0. See docs/module-daemon.md."};
    app.add_option("--interface", o.interface, "network interface of the bus (raw Ethernet, needs CAP_NET_RAW)")
        ->required();
    app.add_option("--robot", o.robot, "robot file (YAML, docs/robot-file.md): this module's descriptor, the "
                                       "control: gains and the protocol: EtherType/group")
        ->required()
        ->check(CLI::ExistingFile);
    app.add_option("--module", o.module, "1-based index K of this module in the robot file")->required();
    app.add_option("--joint", o.joint, "joint hardware: sim:SHM_NAME = vdc-sim-arm's segment, slot K-1")->required();
    app.add_option("--controller", o.controller,
                   "vdc: Steps 4 and 8; torque: apply D's value as the joint torque (ctc/pid baselines), no C reply")
        ->check(CLI::IsMember({"vdc", "torque"}))
        ->capture_default_str();
    app.add_option("--watchdog-periods", o.watchdog_periods,
                   "no valid D for this many control periods -> torque off, brake, fault")
        ->check(CLI::Range(1u, 1000u))
        ->capture_default_str();
    app.add_option("--serial", o.serial, "serial number sent in DISCOVERY_REPLY (≤ 16 ASCII characters; default "
                                         "the module name)");
    app.add_option("--priority", o.priority, "SCHED_FIFO priority of the real-time thread (1..99, 0 = SCHED_OTHER)")
        ->check(CLI::Range(0, 99))
        ->capture_default_str();
    app.add_option("--cpu", o.cpu, "pin the real-time thread to this CPU (-1 = no affinity)")
        ->check(CLI::Range(-1, 1023))
        ->capture_default_str();
    app.add_option("--rx-ring", o.rx_ring_frames,
                   "receive through a PACKET_RX_RING of this many frames (0 = recvmsg; the ring saves a system "
                   "call per frame)")
        ->check(CLI::Range(0, 4096))
        ->capture_default_str();
    app.add_option("--log", o.log, "also write the log to this file");
    app.add_option("--json", o.json, "write diagnostics at exit: state, counters, parameter estimates");
    try {
        app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        return app.exit(e) == 0 ? 0 : 2;
    }

    try {
        std::vector<spdlog::sink_ptr> sinks{std::make_shared<spdlog::sinks::stderr_color_sink_mt>()};
        if (!o.log.empty()) sinks.push_back(std::make_shared<spdlog::sinks::basic_file_sink_mt>(o.log, true));
        auto logger = std::make_shared<spdlog::logger>("vdc-moduled", sinks.begin(), sinks.end());
        spdlog::set_default_logger(logger);
    } catch (const spdlog::spdlog_ex& e) {
        std::fprintf(stderr, "vdc-moduled: --log %s: %s\n", o.log.c_str(), e.what());
        return 2;
    }

    RobotDescription robot;
    try {
        robot = load_robot_file(o.robot);
    } catch (const std::exception& e) {
        std::fprintf(stderr, "vdc-moduled: %s\n", e.what());
        return 2;
    }
    if (o.module < 1 || o.module > robot.modules.size()) {
        std::fprintf(stderr, "vdc-moduled: --module %u: %s has %zu modules (allowed: 1..%zu)\n", o.module,
                     o.robot.c_str(), robot.modules.size(), robot.modules.size());
        return 2;
    }
    if (o.joint.rfind("sim:", 0) != 0 || o.joint.size() <= 4) {
        std::fprintf(stderr, "vdc-moduled: --joint %s: unknown joint hardware (allowed: sim:SHM_NAME)\n",
                     o.joint.c_str());
        return 2;
    }
    const ModuleDescriptor& descriptor = robot.modules[o.module - 1];
    if (o.serial.empty()) o.serial = descriptor.name;
    if (o.serial.size() > 16) {
        std::fprintf(stderr, "vdc-moduled: --serial %s: too long (allowed: 1..16 ASCII characters)\n",
                     o.serial.c_str());
        return 2;
    }
    if (descriptor.name.size() > 32) {
        std::fprintf(stderr, "vdc-moduled: %s: modules[%u].name: longer than the 32 bytes DISCOVERY_REPLY carries\n",
                     o.robot.c_str(), o.module - 1);
        return 2;
    }

    const std::string text = descriptor_text(descriptor);
    NodeIdentity id;
    id.name = proto::fixed_text<32>(descriptor.name.c_str());
    id.serial = proto::fixed_text<16>(o.serial.c_str());
    id.descriptor_text = {reinterpret_cast<const std::uint8_t*>(text.data()), text.size()};
    try {
        id.descriptor_hash = descriptor_hash(text);
    } catch (const std::exception& e) {
        spdlog::error("{}", e.what());
        return 1;
    }
    NodeOptions nopt;
    nopt.controller = o.controller == "torque" ? ControllerMode::torque : ControllerMode::vdc;
    nopt.watchdog_periods = o.watchdog_periods;

    std::unique_ptr<drv::SimulatedJoint> joint;
    std::unique_ptr<drv::EthTransport> eth;
    try {
        joint = std::make_unique<drv::SimulatedJoint>(o.joint.substr(4), o.module - 1);
    } catch (const std::exception& e) {
        spdlog::error("module {}: joint {}: {}", descriptor.name, o.joint, e.what());
        return 1;
    }
    try {
        drv::EthConfig ec;
        ec.interface = o.interface;
        ec.ethertype = robot.protocol.ethertype;
        ec.group = robot.protocol.group_mac;
        ec.min_mtu = kMaxReplyBytes;
        ec.read_first = false;         // one frame per phase: wait, then read
        ec.kernel_timestamps = false;  // the node times frames with rt::now_ns() itself
        ec.rx_ring_frames = o.rx_ring_frames;
        eth = std::make_unique<drv::EthTransport>(ec);
    } catch (const std::exception& e) {
        spdlog::error("module {}: {}", descriptor.name, e.what());
        return 1;
    }

    rt::SpscRing<TransitionRecord> transitions(1024);
    rt::SpscRing<NodeDiagnostics> diagnostics(4);
    ModuleNode node(descriptor, robot.control, id, nopt, *joint, &transitions);

    // Signals go to the main thread only (sigtimedwait below); the RT thread never sees them.
    sigset_t sigs;
    sigemptyset(&sigs);
    sigaddset(&sigs, SIGINT);
    sigaddset(&sigs, SIGTERM);
    sigaddset(&sigs, SIGUSR1);
    pthread_sigmask(SIG_BLOCK, &sigs, nullptr);

    std::atomic<bool> stop{false}, want_diagnostics{false}, rt_ready{false};
    rt::RealtimeReport rep;
    spdlog::info("module {} (K={}) on {} (MAC {}), joint {}, controller {}, watchdog {} periods", descriptor.name,
                 o.module, o.interface, drv::to_string(eth->mac()), o.joint, o.controller, o.watchdog_periods);

    std::thread rt_thread([&] {
        rt::RealtimeSettings rs;
        rs.priority = o.priority;
        rs.cpu = o.cpu;
        rep = rt::apply_realtime(rs);
        rt_ready.store(true, std::memory_order_release);

        std::array<std::uint8_t, proto::kEthMaxPayload> rx{};
        std::array<ReplyFrame, kMaxRepliesPerCall> out{};
        drv::Address master{robot.protocol.group_mac, 0};  // until a CONFIGURE names the master
        auto send = [&](std::size_t n, const drv::Address& sender) {
            for (std::size_t i = 0; i < n; ++i) {
                ReplyFrame& f = out[i];
                // Pad to the Ethernet minimum with zeros (docs/protocol.md §2).
                const std::size_t len = std::max(f.length, proto::kEthMinPayload);
                std::fill(f.bytes.begin() + static_cast<std::ptrdiff_t>(f.length),
                          f.bytes.begin() + static_cast<std::ptrdiff_t>(len), std::uint8_t{0});
                eth->send(f.to_sender ? sender : master, {f.bytes.data(), len});
            }
        };
        while (!stop.load(std::memory_order_relaxed)) {
            const std::int64_t now = rt::now_ns();
            const std::int64_t deadline = std::min(node.next_deadline_ns(), now + kMaxWaitNs);
            drv::Received r;
            const drv::Status st = eth->receive(rx, deadline, r);
            if (st == drv::Status::ok) {
                const bool unicast = r.destination.mac == eth->mac();
                const HandleResult h = node.handle({rx.data(), r.length}, rt::now_ns(), unicast, out);
                if (h.accepted_configure) master = r.source;
                send(h.replies, r.source);
            } else if (st != drv::Status::timed_out && st != drv::Status::truncated) {
                rt::sleep_until_ns(rt::now_ns() + 1'000'000);  // link down: do not spin
            }
            send(node.tick(rt::now_ns(), out), master);
            if (want_diagnostics.exchange(false, std::memory_order_acq_rel)) diagnostics.push(node.diagnostics());
        }
        node.safe_stop();
    });

    bool rt_warned = false;
    timespec wait{0, 50'000'000};
    for (;;) {
        siginfo_t info;
        const int sig = sigtimedwait(&sigs, &info, &wait);
        if (!rt_warned && rt_ready.load(std::memory_order_acquire)) {
            rt_warned = true;
            if (!rep.warnings.empty()) spdlog::warn("real-time settings refused, running on: {}", rep.warnings);
        }
        TransitionRecord tr;
        while (transitions.pop(tr)) log_transition(tr);
        NodeDiagnostics d;
        while (diagnostics.pop(d)) log_diagnostics(d);
        if (sig == SIGUSR1) want_diagnostics.store(true, std::memory_order_release);
        if (sig == SIGINT || sig == SIGTERM) {
            spdlog::info("signal {}: torque off, brake on, detaching", sig == SIGINT ? "SIGINT" : "SIGTERM");
            break;
        }
    }
    stop.store(true, std::memory_order_relaxed);
    rt_thread.join();
    TransitionRecord tr;
    while (transitions.pop(tr)) log_transition(tr);
    const NodeDiagnostics d = node.diagnostics();
    log_diagnostics(d);
    int rc = 0;
    if (!o.json.empty() &&
        !write_json(o.json, descriptor.name, o, d, eth->counters(), rep, transitions.dropped())) {
        spdlog::error("--json {}: cannot write: {}", o.json, std::strerror(errno));
        rc = 1;
    }
    joint.reset();  // detach: torque off, brake engaged
    return rc;
}
