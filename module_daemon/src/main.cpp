// vdc-moduled: the I/O edge around one or more ModuleNodes. For each hosted module it opens
// its bus: raw Ethernet (the bus group and EtherType of docs/protocol.md §2) or SocketCAN (the
// module's node id and identifiers of §6), in the interface's network namespace when --netns
// is given, and the joint hardware its --joint URI
// names (drv::make_joint: sim:, plugin:, and drivers registered in this binary), then runs ONE
// real-time thread (ModuleHost: one wait over every socket → ModuleNode → replies), while the
// main thread drains the nodes' transition rings into spdlog and waits for signals (and builds
// the spare a SIGRTMIN asks for, which the RT thread swaps in). At exit it writes each node's
// diagnostics (--json).
// Exit codes: 0 ok (also after SIGINT/SIGTERM), 1 runtime failure, 2 bad command line/config.
#include <pthread.h>
#include <signal.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <atomic>
#include <memory>
#include <optional>
#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>
#include <string>
#include <thread>

#include "vdcbus/drivers/bus_spec.hpp"
#include "vdcbus/drivers/can_message_transport.hpp"
#include "vdcbus/drivers/eth_transport.hpp"
#include "vdcbus/drivers/netns.hpp"
#include "vdcbus/drivers/joint_factory.hpp"
#include "vdcbus/drivers/joint_fault_text.hpp"
#include "vdcbus/module_daemon/module_host.hpp"
#include "vdcbus/module_daemon/module_list.hpp"
#include "vdcbus/protocol/ethernet.hpp"
#include "vdcbus/robot/key_file.hpp"
#include "vdcbus/robot/robot_file.hpp"
#include "vdcbus/rt/realtime.hpp"
#include "vdcbus/support/command_line.hpp"
#include "vdcbus/support/json_output.hpp"
#include "vdcbus/support/program_log.hpp"

namespace {

using namespace vdc;
using namespace vdc::moduled;
using json = nlohmann::ordered_json;

struct Options {
    std::vector<std::string> modules, interfaces, buses, netns, joints;
    std::vector<unsigned> node_ids;
    std::string auth, auth_key;              // --auth off|required, --auth-key FILE
    std::optional<proto::AuthKey> key;       // loaded from auth_key when auth is required
    std::string robot, spare_robot, controller = "vdc", serial, log, json;
    unsigned watchdog_periods = NodeOptions{}.watchdog_periods;
    int priority = 80;
    int cpu = -1;
    std::size_t rx_ring_frames = 64;  // a B split over frames plus management: far below 64
    unsigned spin_us = 0;
};

using proto::fault_text;

struct BadUsage : std::runtime_error {
    using std::runtime_error::runtime_error;
};

// What a refusal for authentication most likely means, and what to do about it.
const char* auth_hint(AuthNotice a) {
    switch (a) {
        case AuthNotice::no_tag:
            return "frame(s) without a tag refused: does vdc-master run without the bus key? give it the same "
                   "--auth-key (or a station without the key is sending)";
        case AuthNotice::wrong_key:
            return "frame(s) tagged with another key id refused: give every program of the bus the same key file";
        case AuthNotice::bad_tag:
            return "frame(s) whose tag does not check refused: another bus key, a forger, or an earlier session's "
                   "frames (give every program the same key file)";
        case AuthNotice::tagged_without_key:
            return "frame(s) carry keyed tags, but this daemon has no bus key and cannot check them: give it "
                   "--auth-key with the master's key file";
    }
    return "?";
}

void log_transition(const std::string& name, const TransitionRecord& r) {
    if (r.kind == RecordKind::auth)
        spdlog::warn("{}: {} {} (docs/security.md)", name, r.count, auth_hint(r.auth));
    else if (r.kind == RecordKind::replaced)
        spdlog::info("{}: replaced by a spare (serial '{}'); the module taken out was {}, now off and braked", name,
                     std::string(r.serial.data(), proto::fixed_text_length(r.serial)), to_string(r.from));
    else if (r.result == proto::ReportResult::accepted)
        spdlog::info("{}: state {} -> {} on {} (cycle {}, faults {})", name, to_string(r.from), to_string(r.to),
                     to_string(r.event), r.cycle, fault_text(r.fault_bits));
    else
        spdlog::warn("{}: refused {} in state {} ({}; cycle {})", name, to_string(r.event), to_string(r.from),
                     r.result == proto::ReportResult::rejected_invalid ? "invalid value" : "not allowed in this state",
                     r.cycle);
}

void log_diagnostics(const std::string& name, const NodeDiagnostics& d) {
    const auto& c = d.counters;
    spdlog::info(
        "{}: diagnostics: state {} faults {} address {} session {} cycle {} profile {} rate {} Hz | q {:.6f} qd {:.6f} "
        "tau {:.4f} | A {} B {} C {} D {} torque {} | crc {} decode {} session {} stale {} d_without_b {} "
        "held_b {} d_too_old {} d_late {} a_missed {} clamped {} watchdog {} limits {} hw {} (joint: {})",
        name, to_string(d.state), fault_text(d.fault_bits), d.address, d.session, d.cycle, proto::to_string(d.profile),
        d.rate_hz, d.joint_position, d.joint_velocity, d.last_torque, c.a_requests, c.b_received, c.c_replies,
        c.d_received, c.torque_commands, c.crc_errors, c.decode_errors, c.wrong_session, c.stale_cycle,
        c.d_without_b, c.d_with_held_b, c.d_too_old, c.d_late_applied, c.a_request_missed, c.torque_clamped, c.watchdog_trips, c.limit_trips, c.hardware_faults,
        drv::joint_fault_text(d.joint_faults));
    spdlog::info("{}: estimates: joint [I_m k_c k_v c] = [{:.6g} {:.6g} {:.6g} {:.6g}], link masses {:.6g} / {:.6g}",
                 name, d.joint_estimate[0], d.joint_estimate[1], d.joint_estimate[2], d.joint_estimate[3],
                 d.proximal_estimate[0], d.distal_estimate[0]);
}

json node_json(const HostedNode& h, bool open, std::uint32_t replacements, const Options& o, const NodeDiagnostics& d,
               const drv::Counters& t, const rt::RealtimeReport& rep, std::uint64_t log_dropped, const HostCounters& hc,
               std::size_t hosted) {
    const auto& c = d.counters;
    const auto& id = h.node->identity();
    const std::string serial(id.serial.data(), proto::fixed_text_length(id.serial));
    return json{
        {"module", h.name},
        {"module_index", h.module},
        {"bus", h.bus},
        {"auth", o.key ? "required" : "off"},
        {"station", drv::to_string(h.transport->local_address())},
        {"controller", o.controller},
        {"state", to_string(d.state)},
        {"fault_bits", d.fault_bits},
        {"faults", fault_text(d.fault_bits)},
        {"address", d.address},
        {"session", d.session},
        {"cycle", d.cycle},
        {"profile", proto::to_string(d.profile)},
        {"rate_hz", d.rate_hz},
        {"watchdog_periods", o.watchdog_periods},
        {"closed_in_host", !open},
        {"replacements", replacements},
        {"serial", serial},
        {"joint",
         {{"position", d.joint_position},
          {"velocity", d.joint_velocity},
          {"last_torque", d.last_torque},
          {"faults", drv::joint_fault_text(d.joint_faults)}}},
        {"counters",
         {{"frames", c.frames},
          {"a_requests", c.a_requests},
          {"a_replies", c.a_replies},
          {"b_received", c.b_received},
          {"c_replies", c.c_replies},
          {"b_ignored_torque_mode", c.b_ignored_torque_mode},
          {"d_received", c.d_received},
          {"d_without_b", c.d_without_b},
          {"d_with_held_b", c.d_with_held_b},
          {"d_too_old", c.d_too_old},
          {"d_late_applied", c.d_late_applied},
          {"a_request_missed", c.a_request_missed},
          {"torque_commands", c.torque_commands},
          {"torque_clamped", c.torque_clamped},
          {"encoder_saturated", c.encoder_saturated},
          {"crc_errors", c.crc_errors},
          {"decode_errors", c.decode_errors},
          {"wrong_session", c.wrong_session},
          {"stale_cycle", c.stale_cycle},
          {"foreign_source", c.foreign_source},
          {"configure_refused_owned", c.configure_refused_owned},
          {"cycle_not_newer", c.cycle_not_newer},
          {"cycle_beyond_window", c.cycle_beyond_window},
          {"auth_no_tag", c.auth_no_tag},
          {"auth_wrong_key", c.auth_wrong_key},
          {"auth_bad_tag", c.auth_bad_tag},
          {"auth_no_session", c.auth_no_session},
          {"auth_unconfirmed", c.auth_unconfirmed},
          {"auth_bus_keyed_command", c.auth_bus_keyed_command},
          {"management_not_newer", c.management_not_newer},
          {"tagged_without_key", c.tagged_without_key},
          {"not_addressed", c.not_addressed},
          {"ignored_in_state", c.ignored_in_state},
          {"watchdog_trips", c.watchdog_trips},
          {"limit_trips", c.limit_trips},
          {"hardware_faults", c.hardware_faults},
          {"hardware_refusals", c.hardware_refusals},
          {"joint_read_failures", c.joint_read_failures},
          {"missed_command_reports", c.missed_command_reports},
          {"management_rejected", c.management_rejected},
          {"replies_dropped", c.replies_dropped}}},
        {"estimates", {{"proximal", d.proximal_estimate}, {"distal", d.distal_estimate}, {"joint", d.joint_estimate}}},
        {"transport",
         {{"sent", t.sent},
          {"received", t.received},
          {"filtered", t.filtered},
          {"timed_out", t.timed_out},
          {"rx_queue_overflows", t.rx_queue_overflows},
          {"send_errors", t.send_errors},
          {"truncated", t.truncated}}},
        {"realtime", {{"memory_locked", rep.memory_locked}, {"fifo", rep.fifo}, {"pinned", rep.pinned}}},
        {"host",
         {{"nodes", hosted},
          {"wakeups", hc.wakeups},
          {"frames", hc.frames},
          {"spin_hits", hc.spin_hits},
          {"spin_s", 1e-9 * static_cast<double>(hc.spin_ns)},
          {"spin_budget_spent", hc.spin_budget_spent},
          {"max_busy_share", hc.max_busy_share},
          {"busy_seconds_above_90", hc.busy_seconds_above_90},
          {"send_errors", hc.send_errors},
          {"wait_errors", hc.wait_errors},
          {"replaced_nodes", hc.replaced_nodes},
          {"swap_discarded", hc.swap_discarded},
          {"joint_wakeups", hc.joint_wakeups},
          {"joint_wait_changes", hc.joint_wait_changes},
          {"rt_allocations", hc.rt_allocations},
          {"rt_first_allocation", hc.rt_first_allocation_after_ns < 0
                                      ? json()
                                      : json{{"wakeup", hc.rt_first_allocation_wakeup},
                                             {"after_start_s", 1e-9 * static_cast<double>(hc.rt_first_allocation_after_ns)}}}}},
        {"log_records_dropped", log_dropped},
    };
}

// A descriptor a node can be built from: its name fits DISCOVERY_REPLY.
void check_descriptor(const RobotDescription& robot, const std::string& file, unsigned k) {
    if (robot.modules[k - 1].name.size() > kMaxName)
        throw BadUsage(file + ": modules[" + std::to_string(k - 1) + "].name: longer than the " +
                       std::to_string(kMaxName) + " bytes DISCOVERY_REPLY carries");
}

// One node: descriptor, identity, joint, transport (inside its namespace), ModuleNode.
HostedNode open_node(const RobotDescription& robot, const Options& o, unsigned k, std::size_t i, std::size_t count,
                     proto::TagMemo* group_tags) {
    const ModuleDescriptor& descriptor = robot.modules[k - 1];
    HostedNode h;
    h.name = descriptor.name;
    h.module = k;
    const std::string serial = o.serial.empty() ? descriptor.name : per_module(o.serial, k);
    if (serial.empty() || serial.size() > kMaxSerial ||
        !std::all_of(serial.begin(), serial.end(), [](char c) { return c >= 0x20 && c <= 0x7E; }))
        throw BadUsage("--serial " + serial + ": allowed: 1.." + std::to_string(kMaxSerial) +
                       " printable ASCII characters (without --serial the module name is the serial)");
    check_descriptor(robot, o.robot, k);

    try {
        h.joint = drv::make_joint(pick(o.joints, i, count, k), {k, descriptor});
    } catch (const drv::JointUriError& e) {
        throw BadUsage("module " + descriptor.name + ": " + e.what());
    } catch (const std::exception& e) {
        throw std::runtime_error("module " + descriptor.name + ": " + e.what());
    }
    std::string why;
    const std::optional<drv::BusSpec> bus = drv::parse_bus_spec(pick(o.buses, i, count, k), why);
    if (!bus) throw BadUsage("--bus " + why);
    h.bus = drv::to_string(*bus);
    // On CAN the module's node id is its address from power-on (docs/protocol.md §6.2): its
    // position K unless --node-id says otherwise; the master checks it against the chain.
    const unsigned node = o.node_ids.empty() ? k : o.node_ids.size() == 1 ? o.node_ids[0] : o.node_ids[i];
    if (bus->kind == drv::BusKind::can && (node < 1 || node > proto::kCanMaxNode))
        throw BadUsage("module " + descriptor.name + ": CAN node id " + std::to_string(node) + ": allowed 1-" +
                       std::to_string(proto::kCanMaxNode) + " (--node-id; the default is the module's index K)");
    auto open = [&]() -> std::unique_ptr<drv::Transport> {
        if (bus->kind == drv::BusKind::can) return drv::open_can_station(bus->interface, node);
        drv::EthConfig ec;
        ec.interface = bus->interface;
        ec.ethertype = robot.protocol.ethertype;
        ec.group = robot.protocol.group_mac;
        ec.min_mtu = kMaxReplyBytes;
        ec.read_first = false;         // the host waits (epoll) before it reads
        ec.kernel_timestamps = true;   // arrival times: the node applies no D that waited a period
        ec.rx_ring_frames = o.rx_ring_frames;
        return std::make_unique<drv::EthTransport>(ec);
    };
    try {
        if (o.netns.empty()) {
            h.transport = open();
        } else {
            const drv::NetnsScope in(pick(o.netns, i, count, k));
            h.transport = open();
        }
    } catch (const std::exception& e) {
        throw std::runtime_error("module " + descriptor.name + ": " + e.what());
    }
    if (bus->kind == drv::BusKind::can) h.recipe.options.fixed_address = static_cast<std::uint8_t>(node);
    if (o.key) {  // every frame tagged and checked, with this node's station as its identity
        const drv::StationBytes me = drv::station_bytes(h.transport->local_address());
        h.recipe.options.auth = o.key;
        h.recipe.options.identity = me.bytes;
        h.recipe.options.identity_size = me.size;
        h.recipe.options.nonce_seed = random_nonce();
        h.recipe.options.group_tag_memo = group_tags;  // one check per group frame for all hosted nodes
    }
    h.recipe.gains = robot.control;
    h.recipe.options.controller = o.controller == "torque" ? ControllerMode::torque : ControllerMode::vdc;
    h.recipe.options.watchdog_periods = o.watchdog_periods;
    h.recipe.serial = serial;
    h.transitions = std::make_unique<rt::SpscRing<TransitionRecord>>(1024);
    NodeParts parts = build_node(descriptor, h.recipe, serial, *h.joint, h.transitions.get());
    h.descriptor_text = std::move(parts.descriptor_text);
    h.node = std::move(parts.node);
    h.master = drv::Address{robot.protocol.group_mac, 0};  // until a CONFIGURE names the master
    return h;
}

}  // namespace

int main(int argc, char** argv) {
    Options o;
    CLI::App app{
        "vdc-moduled: the module side of a VDC arm (seed Steps 4 and 8) for one module, or several hosted in one\n"
        "process. Each module answers discovery, descriptor reads, CONFIGURE and state commands; each cycle it\n"
        "answers A, runs Step 4 on B and answers C, runs Step 8 on D and commands its joint torque. Safety per\n"
        "module: watchdog, limits from its descriptor, no torque before enabled. One real-time thread serves\n"
        "every hosted module. Signals (K: the module's 1-based index, sent as the value with sigqueue):\n"
        "  SIGUSR1         log the diagnostics of every module\n"
        "  SIGUSR2 K       close module K: torque off, brake on, no more answers (a module that died)\n"
        "  SIGRTMIN K      replace module K with a spare: a fresh node (state boot, counters zero, serial\n"
        "                  SERIAL-r1, -r2, ...) on the same joint and socket, with module K of --spare-robot\n"
        "                  as its descriptor (else module K of --robot); the other modules run on\n"
        "  SIGINT/SIGTERM  torque off, brake on, exit 0\n"
        "See docs/module-daemon.md."};
    vdc::support::add_version_flag(app, "vdc-moduled");
    app.add_option("--module", o.modules,
                   "1-based index K of the module in the robot file; repeatable, also as a list or range "
                   "(--module 3, --module 1-12, --module 1,4,7)")
        ->required();
    auto* bus_opt = app.add_option(
        "--bus", o.buses,
        "the bus: eth:IFACE (raw Ethernet, needs CAP_NET_RAW) or can:IFACE (SocketCAN: CAN FD on an interface of "
        "MTU 72, classic CAN on MTU 16; docs/protocol.md section 6): one for every module ({K} in the name becomes "
        "the module's index), or one per module in --module order");
    auto* if_opt = app.add_option("--interface", o.interfaces, "the same as --bus eth:IFACE");
    bus_opt->excludes(if_opt);
    app.add_option("--node-id", o.node_ids,
                   "CAN only: the module's node id, which is its address on CAN (the master requires it to be the "
                   "module's position in the chain): one for every module or one per module (default: K)")
        ->check(CLI::Range(1u, static_cast<unsigned>(proto::kCanMaxNode)));
    app.add_option("--netns", o.netns,
                   "open the interface inside this network namespace (`ip netns` name or path, needs "
                   "CAP_SYS_ADMIN): one for every module ({K} becomes the index) or one per module")
        ->take_all();
    app.add_option("--robot", o.robot, "robot file (YAML, docs/robot-file.md): the modules' descriptors, the "
                                       "control: gains and the protocol: EtherType/group")
        ->required()
        ->check(CLI::ExistingFile);
    app.add_option("--spare-robot", o.spare_robot,
                   "robot file whose module K is the descriptor of the spare that SIGRTMIN K puts in (e.g. an "
                   "incompatible link length); it must describe every hosted module. Default: module K of --robot. "
                   "Only the descriptors are used; gains stay those of --robot")
        ->check(CLI::ExistingFile);
    app.add_option("--joint", o.joints,
                   "joint hardware as a URI: one for every module ({K} becomes the module's index, e.g. "
                   "cia402:can0:{K}), or one per module in --module order. Forms:\n" +
                       drv::joint_uri_help() +
                       "A bad URI or arguments exit 2, hardware that cannot be opened 1 (docs/hardware.md)")
        ->required()
        ->take_all();
    app.add_option("--controller", o.controller,
                   "vdc: Steps 4 and 8; torque: apply D's value as the joint torque (ctc/pid baselines), no C reply")
        ->check(CLI::IsMember({"vdc", "torque"}))
        ->capture_default_str();
    app.add_option("--watchdog-periods", o.watchdog_periods,
                   "no valid D for this many control periods -> torque off, brake, fault")
        ->check(CLI::Range(1u, 1000u))
        ->capture_default_str();
    app.add_option("--serial", o.serial, "serial number sent in DISCOVERY_REPLY (≤ 16 ASCII characters; default "
                                         "the module name; with several modules it must contain {K})");
    app.add_option("--priority", o.priority, "SCHED_FIFO priority of the real-time thread (1..99, 0 = SCHED_OTHER)")
        ->check(CLI::Range(0, 99))
        ->capture_default_str();
    app.add_option("--cpu", o.cpu, "pin the real-time thread to this CPU (-1 = no affinity)")
        ->check(CLI::Range(-1, 1023))
        ->capture_default_str();
    app.add_option("--rx-ring", o.rx_ring_frames,
                   "receive through a PACKET_RX_RING of this many frames per module (0 = recvmsg; the ring saves a "
                   "system call per frame)")
        ->check(CLI::Range(0, 4096))
        ->capture_default_str();
    app.add_option("--spin-us", o.spin_us,
                   "after a wake-up that brought frames, poll every socket this long before sleeping again (0 = "
                   "always sleep; for a host pinned to a CPU of its own, docs/module-daemon.md)")
        ->check(CLI::Range(0u, 100000u))
        ->capture_default_str();
    app.add_option("--auth", o.auth,
                   "off: frames carry no tag; required: every frame must carry a valid keyed tag of its sender, "
                   "and every reply is tagged (default: required when --auth-key is given, else off; "
                   "docs/security.md)")
        ->check(CLI::IsMember({"off", "required"}));
    app.add_option("--auth-key", o.auth_key,
                   "the bus key file (YAML key_id and key; mode 0600, owned by the user running the daemon)");
    app.add_option("--log", o.log, "also write the messages to this file (with time stamps)");
    app.add_option("--json", o.json,
                   "write diagnostics at exit: state, counters, parameter estimates (with several modules the "
                   "name must contain {K}: one file per module)");
    if (const auto rc = vdc::support::parse_command_line(app, argc, argv)) return *rc;

    if (!support::open_program_log("vdc-moduled", o.log)) return 2;

    RobotDescription robot, spare;
    std::vector<unsigned> ks;
    try {
        robot = load_robot_file(o.robot);
        ks = parse_module_list(o.modules, static_cast<unsigned>(robot.modules.size()), o.robot);
        if (!o.spare_robot.empty()) {
            spare = load_robot_file(o.spare_robot);
            for (const unsigned k : ks) {
                if (k > spare.modules.size())
                    throw BadUsage("--spare-robot " + o.spare_robot + ": has " + std::to_string(spare.modules.size()) +
                                   " modules, but module " + std::to_string(k) +
                                   " is hosted (it must describe every hosted module)");
                check_descriptor(spare, o.spare_robot, k);
            }
        }
        if (o.buses.empty() && o.interfaces.empty()) throw BadUsage("the bus is required: --bus eth:IFACE|can:IFACE");
        if (o.auth.empty()) o.auth = o.auth_key.empty() ? "off" : "required";
        if (o.auth == "required" && o.auth_key.empty())
            throw BadUsage("--auth required needs the bus key: --auth-key FILE (docs/security.md)");
        if (o.auth == "required") o.key = load_bus_key(o.auth_key);
        for (const auto& i : o.interfaces) o.buses.push_back("eth:" + i);
        check_per_module("--bus", o.buses, ks.size());
        const auto on_can = [](const std::string& b) { return b.rfind("can:", 0) == 0; };
        if (std::any_of(o.buses.begin(), o.buses.end(), on_can) && !std::all_of(o.buses.begin(), o.buses.end(), on_can))
            throw BadUsage("--bus: the hosted modules are on one kind of bus (all eth: or all can:)");
        if (o.node_ids.size() == 1 && ks.size() > 1)
            throw BadUsage("--node-id: one node id for " + std::to_string(ks.size()) +
                           " modules; node ids are unique on a bus (leave it out: module K is node K)");
        if (o.node_ids.size() > 1 && o.node_ids.size() != ks.size())
            throw BadUsage("--node-id: " + std::to_string(o.node_ids.size()) + " given for " +
                           std::to_string(ks.size()) + " modules (one for all, or one per module)");
        check_per_module("--netns", o.netns, ks.size());
        check_per_module("--joint", o.joints, ks.size());
        if (ks.size() > 1 && !o.json.empty() && o.json.find("{K}") == std::string::npos)
            throw BadUsage("--json " + o.json + ": with " + std::to_string(ks.size()) +
                           " modules the file name must contain {K} (one file per module)");
        if (ks.size() > 1 && !o.serial.empty() && o.serial.find("{K}") == std::string::npos)
            throw BadUsage("--serial " + o.serial + ": with several modules it must contain {K}");
    } catch (const std::exception& e) {
        spdlog::error("{}", e.what());
        return 2;
    }

    // Stepped only by the real-time thread, like the nodes it serves; outlives them.
    const auto group_tags = std::make_unique<proto::TagMemo>();
    std::vector<HostedNode> nodes;
    try {
        for (std::size_t i = 0; i < ks.size(); ++i)
            nodes.push_back(open_node(robot, o, ks[i], i, ks.size(), group_tags.get()));
    } catch (const BadUsage& e) {
        spdlog::error("{}", e.what());
        return 2;
    } catch (const std::exception& e) {
        spdlog::error("{}", e.what());
        return 1;  // the nodes opened so far detach (torque off, brake on) as `nodes` goes
    }
    for (std::size_t i = 0; i < nodes.size(); ++i) {
        const HostedNode& h = nodes[i];
        spdlog::info("module {} (K={}) on {} ({}), joint {}, controller {}, watchdog {} periods", h.name, h.module, h.bus,
                     drv::to_string(h.transport->local_address()), pick(o.joints, i, nodes.size(), h.module),
                     o.controller, o.watchdog_periods);
    }
    if (o.key)  // the same fingerprint in every program's log: one key on the whole bus
        spdlog::info("auth required: bus key id {}, fingerprint {} ({})", o.key->id, key_fingerprint(*o.key), o.auth_key);

    HostOptions hopt;
    hopt.spin_ns = static_cast<std::int64_t>(o.spin_us) * 1000;
    // Ethernet pads every frame to its minimum payload; CAN frames go as they are.
    hopt.min_payload = o.buses[0].rfind("eth:", 0) == 0 ? proto::kEthMinPayload : 0;
    std::unique_ptr<ModuleHost> host;
    try {
        host = std::make_unique<ModuleHost>(std::move(nodes), hopt);
    } catch (const std::exception& e) {
        spdlog::error("{}", e.what());
        return 1;
    }
    if (host->size() > 1) spdlog::info("hosting {} modules on one real-time thread", host->size());

    // Signals go to the main thread only (sigtimedwait below); the RT thread never sees them.
    sigset_t sigs;
    sigemptyset(&sigs);
    for (int s : {SIGINT, SIGTERM, SIGUSR1, SIGUSR2, SIGRTMIN}) sigaddset(&sigs, s);
    pthread_sigmask(SIG_BLOCK, &sigs, nullptr);

    std::atomic<bool> stop{false}, rt_ready{false};
    rt::RealtimeReport rep;
    std::thread rt_thread([&] {
        rt::RealtimeSettings rs;
        rs.priority = o.priority;
        rs.cpu = o.cpu;
        rep = rt::apply_realtime(rs);
        rt_ready.store(true, std::memory_order_release);
        host->run(stop);
    });

    auto drain_logs = [&] {
        for (std::size_t i = 0; i < host->size(); ++i) {
            TransitionRecord tr;
            while (host->node(i).transitions->pop(tr)) log_transition(host->node(i).name, tr);
        }
        ModuleHost::Snapshot s;
        while (host->snapshots().pop(s)) log_diagnostics(host->node(s.node).name, s.diagnostics);
    };
    bool rt_warned = false;
    timespec wait{0, 50'000'000};
    for (;;) {
        siginfo_t info;
        const int sig = sigtimedwait(&sigs, &info, &wait);
        if (!rt_warned && rt_ready.load(std::memory_order_acquire)) {
            rt_warned = true;
            if (!rep.warnings.empty()) spdlog::warn("real-time settings refused, running on: {}", rep.warnings);
        }
        drain_logs();
        if (sig == SIGUSR1) host->request_diagnostics();
        if (sig == SIGUSR2) {
            const int k = info.si_code == SI_QUEUE ? info.si_value.sival_int : 0;
            const auto it = std::find(ks.begin(), ks.end(), static_cast<unsigned>(k));
            if (it == ks.end()) {
                spdlog::warn("SIGUSR2 with value {}: not a hosted module (send it with sigqueue and the index K)", k);
            } else {
                spdlog::warn("{}: closing on request (SIGUSR2): torque off, brake on, no more answers",
                             host->node(static_cast<std::size_t>(it - ks.begin())).name);
                host->request_close(static_cast<std::size_t>(it - ks.begin()));
            }
        }
        if (sig == SIGRTMIN) {
            const int k = info.si_code == SI_QUEUE ? info.si_value.sival_int : 0;
            const auto it = std::find(ks.begin(), ks.end(), static_cast<unsigned>(k));
            if (it == ks.end()) {
                spdlog::warn("SIGRTMIN with value {}: not a hosted module (send it with sigqueue and the index K)", k);
            } else {
                const auto i = static_cast<std::size_t>(it - ks.begin());
                const ModuleDescriptor& d = o.spare_robot.empty() ? robot.modules[k - 1] : spare.modules[k - 1];
                try {
                    const std::string serial = host->request_replace(i, d);
                    spdlog::info("{}: replacing with a spare (SIGRTMIN): serial '{}', descriptor {} of {}",
                                 host->node(i).name, serial, d.name, o.spare_robot.empty() ? o.robot : o.spare_robot);
                } catch (const std::exception& e) {
                    spdlog::warn("{}: SIGRTMIN ignored: {}", host->node(i).name, e.what());
                }
            }
        }
        host->collect_replaced();
        if (sig == SIGINT || sig == SIGTERM) {
            spdlog::info("signal {}: torque off, brake on, detaching", sig == SIGINT ? "SIGINT" : "SIGTERM");
            break;
        }
    }
    stop.store(true, std::memory_order_relaxed);
    rt_thread.join();
    drain_logs();
    if (o.key && host->size() > 1)  // read after the real-time thread has stopped
        spdlog::info("auth: {} group-frame tag checks shared between the {} hosted nodes", group_tags->reused(),
                     host->size());
    int rc = 0;
    for (std::size_t i = 0; i < host->size(); ++i) {
        HostedNode& h = host->node(i);
        const NodeDiagnostics d = h.node->diagnostics();
        log_diagnostics(h.name, d);
        const std::string driver = h.joint->diagnostics();  // the RT thread has stopped: it may allocate
        if (!driver.empty()) spdlog::info("{}: joint driver: {}", h.name, driver);
        if (o.json.empty()) continue;
        try {
            json j = node_json(h, host->is_open(i), host->replacements(i), o, d, h.transport->counters(), rep,
                               h.transitions->dropped(), host->counters(), host->size());
            if (!driver.empty()) j["joint"]["driver"] = driver;
            support::write_json(j, per_module(o.json, h.module));
        } catch (const std::exception& e) {
            spdlog::error("{}", e.what());
            rc = 1;
        }
    }
    host.reset();  // detach every joint: torque off, brake engaged
    return rc;
}
