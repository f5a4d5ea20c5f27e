// vdc-drive-sim: the device side of a CiA 402 servo drive (cyclic synchronous torque) on a
// SocketCAN interface, for the CANopen joint driver and for trying CANopen by hand with
// can-utils. The drive itself is DriveDevice (I/O-free); this file is the edge: the socket,
// the clock, signals, logs and the JSON report. docs/canopen.md.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <signal.h>

#include <atomic>
#include <cstdio>
#include <memory>
#include <string>

#include "drive_device.hpp"
#include "joint_model.hpp"
#include "segment_joint.hpp"
#include "vdcbus/canopen/can_port.hpp"
#include "vdcbus/canopen/cia402.hpp"
#include "vdcbus/canopen/cob_id.hpp"
#include "vdcbus/canopen/emcy.hpp"
#include "vdcbus/rt/clock.hpp"
#include "vdcbus/support/command_line.hpp"
#include "vdcbus/support/json_output.hpp"
#include "vdcbus/support/program_log.hpp"

using namespace vdc;
using namespace vdc::drive_sim;

namespace {

std::atomic<bool> g_stop{false};
std::atomic<int> g_fault_requests{0};
void on_stop(int) { g_stop = true; }
void on_fault(int) { g_fault_requests.fetch_add(1); }

struct Options {
    std::string interface;
    unsigned node = 1;
    std::string segment;
    unsigned module = 0;
    OwnJointParams own;
    double counts_per_revolution = 131072;
    double gear_ratio = 100;
    double position_offset = 0;
    int direction = 1;
    double rated_torque = 1.27;
    unsigned max_torque = 3000;
    unsigned heartbeat_ms = 100;
    unsigned sync_timeout_ms = 0;
    unsigned over_torque_cycles = 10;
    std::string fault_code_text = "0x4310";
    double fault_after = 0;
    std::uint32_t serial = 1;
    double duration = 0;
    std::string json;
    std::string log;
};

void flush(Outbox& out, drv::Transport& t, std::uint64_t& send_errors) {
    for (std::size_t i = 0; i < out.size; ++i)
        if (canopen::send_frame(t, out.frames[i]) != drv::Status::ok) ++send_errors;
    out.clear();
}

nlohmann::ordered_json report(const DriveDevice& d, const Options& o, drv::CanTransport& t, std::uint64_t send_errors,
                              double wall_s) {
    const DriveCounters& c = d.counters();
    const auto& s = d.sdo_counters();
    const drv::Counters tc = t.counters();
    nlohmann::ordered_json j = {
        {"program", "vdc-drive-sim"},
        {"interface", o.interface},
        {"node", o.node},
        {"joint", o.segment.empty() ? "own" : "segment " + o.segment + " module " + std::to_string(o.module)},
        {"wall_time_s", wall_s},
        {"nmt_state", canopen::to_string(d.nmt_state())},
        {"power_state", canopen::cia402::to_string(d.power_state())},
        {"statusword", c.statusword},
        {"counters",
         {{"frames", c.frames},
          {"syncs", c.syncs},
          {"rpdos", c.rpdos},
          {"rpdo_length_errors", c.rpdo_length_errors},
          {"tpdos", c.tpdos},
          {"nmt_commands", c.nmt_commands},
          {"boot_ups", c.boot_ups},
          {"heartbeats", c.heartbeats},
          {"emcys", c.emcys},
          {"faults", c.faults},
          {"fault_resets", c.fault_resets},
          {"torque_clipped", c.torque_clipped},
          {"sync_timeouts", c.sync_timeouts},
          {"sensor_errors", c.sensor_errors},
          {"send_errors", send_errors}}},
        {"sdo",
         {{"requests", s.requests},
          {"uploads", s.uploads},
          {"downloads", s.downloads},
          {"segmented", s.segmented},
          {"aborts_sent", s.aborts_sent},
          {"aborts_received", s.aborts_received},
          {"timeouts", s.timeouts},
          {"last_abort", s.last_abort}}},
        {"last_emcy_code", c.last_emcy_code},
        {"target_torque_per_mille", c.target_torque},
        {"torque_actual_per_mille", c.torque_actual},
        {"applied_torque_nm", c.applied_torque_nm},
        {"position_increments", c.position},
        {"transport",
         {{"sent", tc.sent}, {"received", tc.received}, {"filtered", tc.filtered},
          {"rx_queue_overflows", tc.rx_queue_overflows}, {"send_errors", tc.send_errors},
          {"bus_error_frames", t.bus_errors().error_frames}}},
    };
    return j;
}

}  // namespace

int main(int argc, char** argv) {
    Options o;
    CLI::App app{
        "vdc-drive-sim: a CiA 402 servo drive (CANopen, cyclic synchronous torque, mode 10) on a SocketCAN\n"
        "interface, classic CAN. NMT slave with boot-up and heartbeat (0x1017), SDO server (expedited and\n"
        "segmented) over its object dictionary, PDOs by their mapping, SYNC-driven: on each SYNC it applies the\n"
        "last RPDO and sends its TPDOs. EMCY on faults. The joint is joint K of the virtual arm (--segment\n"
        "--module) or one of its own (--inertia, --viscous, --coulomb). Signals: SIGUSR1 raises --fault-code;\n"
        "SIGINT/SIGTERM end it. See docs/canopen.md."};
    vdc::support::add_version_flag(app, "vdc-drive-sim");
    app.add_option("--interface", o.interface, "CAN interface (e.g. can0, vcan0)")->required();
    app.add_option("--node", o.node, "CANopen node id (1..127)")->check(CLI::Range(1u, 127u))->capture_default_str();
    auto* seg = app.add_option("--segment", o.segment,
                               "shared segment of the MuJoCo virtual arm (vdc-sim-arm --shm NAME): the drive moves "
                               "its joint --module");
    app.add_option("--module", o.module, "1-based module K of --segment whose joint this drive is (1..64)")
        ->check(CLI::Range(1u, 64u))
        ->needs(seg);
    app.add_option("--inertia", o.own.inertia, "own joint: inertia at the joint, kg·m² (> 0)")
        ->check(CLI::Range(1e-9, 1e6))
        ->capture_default_str();
    app.add_option("--viscous", o.own.viscous, "own joint: viscous friction, N·m·s/rad (>= 0)")
        ->check(CLI::Range(0.0, 1e6))
        ->capture_default_str();
    app.add_option("--coulomb", o.own.coulomb, "own joint: Coulomb friction, N·m (>= 0)")
        ->check(CLI::Range(0.0, 1e6))
        ->capture_default_str();
    app.add_option("--initial-position", o.own.position, "own joint: position at power-on, rad")
        ->check(CLI::Range(-1e3, 1e3))
        ->capture_default_str();
    app.add_option("--counts-per-rev", o.counts_per_revolution,
                   "encoder increments per motor revolution (0x608F:01; 1..2^31)")
        ->check(CLI::Range(1.0, 2147483648.0))
        ->capture_default_str();
    app.add_option("--gear", o.gear_ratio, "gear ratio: motor revolutions per joint revolution (0.001..100000)")
        ->check(CLI::Range(0.001, 100000.0))
        ->capture_default_str();
    app.add_option("--position-offset", o.position_offset, "joint angle (rad) at which the encoder reads 0")
        ->check(CLI::Range(-1e3, 1e3))
        ->capture_default_str();
    app.add_option("--direction", o.direction, "1, or -1 when the motor is mounted the other way round")
        ->check(CLI::IsMember({1, -1}))
        ->capture_default_str();
    app.add_option("--rated-torque", o.rated_torque, "motor rated torque, N·m (0x6076 = this × 1000 mN·m; 0.001..4e6)")
        ->check(CLI::Range(0.001, 4e6))
        ->capture_default_str();
    app.add_option("--max-torque", o.max_torque, "max torque 0x6072, per mille of rated torque (0..32767)")
        ->check(CLI::Range(0u, 32767u))
        ->capture_default_str();
    app.add_option("--heartbeat-ms", o.heartbeat_ms, "producer heartbeat time 0x1017 after a reset, ms (0 = off, ..65535)")
        ->check(CLI::Range(0u, 65535u))
        ->capture_default_str();
    app.add_option("--sync-timeout-ms", o.sync_timeout_ms,
                   "no SYNC for this long while operation enabled: fault, EMCY 0x8100 (0 = off, ..60000)")
        ->check(CLI::Range(0u, 60000u))
        ->capture_default_str();
    app.add_option("--over-torque-cycles", o.over_torque_cycles,
                   "SYNCs in a row with the target torque beyond 0x6072 before the fault EMCY 0x8311 (0 = never, "
                   "..1000000)")
        ->check(CLI::Range(0u, 1000000u))
        ->capture_default_str();
    app.add_option("--fault-code", o.fault_code_text,
                   "EMCY code that SIGUSR1 and --fault-after raise (0x0001..0xFFFF)")
        ->capture_default_str();
    app.add_option("--fault-after", o.fault_after, "raise --fault-code this many seconds after start (0 = never)")
        ->check(CLI::Range(0.0, 1e6))
        ->capture_default_str();
    app.add_option("--serial", o.serial, "serial number 0x1018:04")->capture_default_str();
    app.add_option("--duration", o.duration, "run this many seconds (0 = until SIGINT/SIGTERM)")
        ->check(CLI::Range(0.0, 1e7))
        ->capture_default_str();
    app.add_option("--json", o.json, "at exit, write the counters as JSON to FILE ('-' = stdout)");
    app.add_option("--log", o.log, "also write the messages to this file (with time stamps)");
    if (const auto rc = vdc::support::parse_command_line(app, argc, argv)) return *rc;
    if (!support::open_program_log("vdc-drive-sim", o.log)) return 2;
    if (!o.segment.empty() && o.module == 0) {
        spdlog::error("--segment {} needs --module K (1..64): which joint of the arm this drive moves", o.segment);
        return 2;
    }
    unsigned long fault_code = 0;
    {
        char* end = nullptr;
        fault_code = std::strtoul(o.fault_code_text.c_str(), &end, 0);
        if (o.fault_code_text.empty() || *end != '\0' || fault_code == 0 || fault_code > 0xFFFF) {
            spdlog::error("--fault-code '{}': must be an EMCY code 0x0001..0xFFFF (e.g. 0x4310)", o.fault_code_text);
            return 2;
        }
    }

    DriveConfig cfg;
    cfg.node = static_cast<std::uint8_t>(o.node);
    cfg.scaling = {o.counts_per_revolution, o.gear_ratio, o.position_offset, o.direction, o.rated_torque};
    cfg.max_torque = static_cast<std::uint16_t>(o.max_torque);
    cfg.heartbeat_ms = static_cast<std::uint16_t>(o.heartbeat_ms);
    cfg.sync_timeout_ns = static_cast<std::int64_t>(o.sync_timeout_ms) * 1'000'000;
    cfg.over_torque_cycles = o.over_torque_cycles;
    cfg.serial = o.serial;

    std::unique_ptr<JointModel> joint;
    std::unique_ptr<drv::CanTransport> bus;
    try {
        if (!o.segment.empty()) joint = std::make_unique<SegmentJoint>(o.segment, o.module - 1);
        else joint = std::make_unique<OwnJoint>(o.own);
        bus = std::make_unique<drv::CanTransport>(
            canopen::classic_can_config(o.interface, canopen::device_filters(cfg.node)));
    } catch (const std::exception& e) {
        spdlog::error("{}", e.what());
        return 1;
    }

    struct sigaction sa {};
    sa.sa_handler = on_stop;
    sigaction(SIGINT, &sa, nullptr);
    sigaction(SIGTERM, &sa, nullptr);
    sa.sa_handler = on_fault;
    sigaction(SIGUSR1, &sa, nullptr);

    DriveDevice drive(cfg, *joint);
    Outbox out;
    std::uint64_t send_errors = 0;
    const std::int64_t start = rt::now_ns();
    const std::int64_t end = o.duration > 0 ? start + static_cast<std::int64_t>(o.duration * 1e9) : INT64_MAX;
    const std::int64_t fault_at = o.fault_after > 0 ? start + static_cast<std::int64_t>(o.fault_after * 1e9) : INT64_MAX;
    bool fault_after_done = false;
    drive.power_on(start, out);
    flush(out, *bus, send_errors);
    spdlog::info("node {} on {} (classic CAN): boot-up sent; joint: {}; {} increments/rev, gear {}, rated torque {} N·m, "
                 "direction {}",
                 o.node, o.interface, o.segment.empty() ? "its own" : o.segment + " module " + std::to_string(o.module),
                 o.counts_per_revolution, o.gear_ratio, o.rated_torque, o.direction);

    canopen::NmtState nmt = drive.nmt_state();
    canopen::cia402::State power = drive.power_state();
    std::uint64_t emcys = 0;
    int faults_seen = 0;
    std::int64_t longest_gap = 0, longest_gap_at = 0, prev = rt::now_ns();
    std::int64_t sync_response_max = 0, sync_response_sum = 0, sync_responses = 0;
    while (!g_stop) {
        std::int64_t now = rt::now_ns();
        if (now - prev > longest_gap) {  // the drive did not run: its heartbeat and TPDOs were late
            longest_gap = now - prev;
            longest_gap_at = now - start;
        }
        prev = now;
        if (now >= end) break;
        canopen::Frame f;
        drv::MonoNs stamp = 0;
        // Sleep until a frame comes or the drive has something to send on its own (a heartbeat, an
        // SDO timeout, the SYNC watchdog), at most 20 ms: no wake-ups for nothing, which on a slow
        // guest with one drive per module is what a 1 ms tick would cost.
        const std::int64_t wake =
            std::min({end, drive.next_poll_ns(now), now + 20'000'000, fault_after_done ? INT64_MAX : fault_at});
        const drv::Status s = canopen::receive_frame(*bus, wake, f, &stamp);
        const bool sync = s == drv::Status::ok && f.id == canopen::cob::sync;
        if (s == drv::Status::ok) drive.on_frame(f, stamp, out);
        if (sync) {  // SYNC (kernel stamp) to the TPDOs sent: what the master's lead must cover
            flush(out, *bus, send_errors);
            const std::int64_t took = rt::now_ns() - stamp;
            sync_response_max = std::max(sync_response_max, took);
            sync_response_sum += took;
            ++sync_responses;
        }
        now = rt::now_ns();
        if (const int r = g_fault_requests.load(); r != faults_seen || (!fault_after_done && now >= fault_at)) {
            if (now >= fault_at) fault_after_done = true;
            faults_seen = r;
            spdlog::info("raising fault 0x{:04X} ({})", fault_code,
                         canopen::emcy_code_text(static_cast<std::uint16_t>(fault_code)));
            drive.raise_fault(static_cast<std::uint16_t>(fault_code), out);
        }
        drive.poll(now, out);
        flush(out, *bus, send_errors);
        if (drive.nmt_state() != nmt) {
            spdlog::info("NMT {} -> {}", canopen::to_string(nmt), canopen::to_string(drive.nmt_state()));
            nmt = drive.nmt_state();
        }
        if (drive.power_state() != power) {
            spdlog::info("CiA 402 {} -> {} (statusword 0x{:04X})", canopen::cia402::to_string(power),
                         canopen::cia402::to_string(drive.power_state()), drive.counters().statusword);
            power = drive.power_state();
        }
        if (drive.counters().emcys != emcys) {
            emcys = drive.counters().emcys;
            spdlog::info("EMCY 0x{:04X} {}", drive.counters().last_emcy_code,
                         canopen::emcy_code_text(drive.counters().last_emcy_code));
        }
    }
    joint->actuate(false, true, 0.0);
    const double wall = (rt::now_ns() - start) * 1e-9;
    spdlog::info("stopped after {:.1f} s: {} SYNCs, {} RPDOs, {} TPDOs, {} SDO requests, {} EMCYs", wall,
                 drive.counters().syncs, drive.counters().rpdos, drive.counters().tpdos, drive.sdo_counters().requests,
                 drive.counters().emcys);
    spdlog::info("longest pause between two turns of the loop: {:.1f} ms, {:.3f} s after the start (one turn waits "
                 "at most 20 ms for a frame)",
                 longest_gap * 1e-6, longest_gap_at * 1e-9);
    if (!o.json.empty()) {
        try {
            auto j = report(drive, o, *bus, send_errors, wall);
            j["longest_loop_pause_ms"] = longest_gap * 1e-6;
            j["longest_loop_pause_at_s"] = longest_gap_at * 1e-9;
            j["sync_response_ms"] = {{"max", sync_response_max * 1e-6},
                                     {"mean", sync_responses > 0 ? sync_response_sum * 1e-6 / sync_responses : 0.0}};
            if (auto* seg = dynamic_cast<SegmentJoint*>(joint.get())) {
                // How often a SYNC's sample waited for the arm's step, and gave up (then the
                // sample is of the step before: stale by one period).
                const drv::LockstepWaitStats& w = seg->joint().lockstep_wait_stats();
                j["lockstep_read_wait"] = {
                    {"waits", w.waits}, {"gave_up", w.gave_up}, {"blocked", w.blocked}, {"timed_out", w.timed_out}};
            }
            support::write_json(j, o.json);
        } catch (const std::exception& e) {
            spdlog::error("{}", e.what());
            return 1;
        }
    }
    return 0;
}
