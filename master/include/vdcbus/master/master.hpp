// vdc-master's options and the working memory of the control cycle (docs/master.md).
// Everything the cycle touches is sized here, at start-up.
#pragma once
#include <array>
#include <atomic>
#include <cstdint>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "vdcbus/core/master_law.hpp"
#include "vdcbus/core/signal_recreation.hpp"
#include "vdcbus/drivers/bus_spec.hpp"
#include "vdcbus/drivers/transport.hpp"
#include "vdcbus/master/baseline_laws.hpp"
#include "vdcbus/master/cycle_record.hpp"
#include "vdcbus/master/limits.hpp"
#include "vdcbus/master/master_counters.hpp"
#include "vdcbus/master/module_slot.hpp"
#include "vdcbus/master/reply_tracker.hpp"
#include "vdcbus/master/trajectory.hpp"
#include "vdcbus/protocol/auth.hpp"
#include "vdcbus/protocol/config.hpp"
#include "vdcbus/protocol/cyclic.hpp"
#include "vdcbus/robot/robot_description.hpp"
#include "vdcbus/rt/spsc_ring.hpp"

namespace vdc::master {

enum class Controller { vdc, ctc, pid };
const char* to_string(Controller c);

// What a lost or faulted module does to the run: hold the arm and wait for the module (or a
// spare) to come back, or stop the arm and end the run (exit 1).
enum class OnLoss { hold, stop };
const char* to_string(OnLoss l);

struct MasterOptions {
    double rate_hz = 1000.0;
    double duration_s = 10.0;
    proto::Profile profile = proto::Profile::compact16;
    Controller controller = Controller::vdc;
    TrajectoryOptions trajectory;
    // A missing reply is held this many cycles in a row before the arm is stopped: 50, for the
    // same measured stalls as the modules' watchdog (module_node.hpp, docs/results.md).
    std::uint32_t hold_cycles = 50;
    // Recovery (docs/master.md, "Recovery"). hold: the arm is held (every module stopped, torque
    // off, brakes on), the bus kept alive and the vacant position rediscovered every
    // discovery_window_s; a module that fits it is configured into the session, and the arm
    // resumes automatically (auto_resume) or when the operator asks (SIGUSR1: `resume`).
    OnLoss on_loss = OnLoss::hold;
    bool auto_resume = false;
    // After a resume the trajectory restarts at the measured pose, time-warped over this long
    // so that it starts at rest (resume_ramp.hpp). 0.5 s is an eighth of the standard
    // trajectory's slowest period (4 s at 0.25 Hz): short, yet the warp's own term q'(s)·s̈
    // stays small, since q'(s) is still near 0 while s̈ (≤ 1.5/T) is large.
    double resume_ramp_s = 0.5;
    // Reply deadlines as fractions of the period after the programmed wake-up.
    double a_deadline_fraction = 0.35;
    double c_deadline_fraction = 0.8;
    // Real time (rt::apply_realtime); refusals are printed and the master runs on.
    int priority = 80;
    int cpu = 1;
    bool lock_memory = true;
    drv::WaitMode wait_mode = drv::WaitMode::sleep;  // --wait: how the cyclic phase waits for replies
    // --rx-ring: PACKET_RX_RING slots (0 = recvmsg). Off by default: a sleeping master empties
    // the ring faster than replies come and sleeps again mid-burst (bench_transport_rtt: a
    // 12-reply burst 1.42-1.54 × slower than recvmsg); with --wait spin it pays (0.86-0.93 ×).
    std::size_t rx_ring_frames = 0;
    // The kind of bus (the edge opens it; the node only follows its rules). On CAN
    // (docs/protocol.md §6): a module's address is its node id, set at installation
    // (vdc-moduled --node-id), because its identifiers carry it from power-on, so the master
    // checks the chain against the node ids (and orders it by them without a robot file)
    // instead of assigning addresses; and B and D carry one package each, one identifier per module.
    drv::BusKind bus = drv::BusKind::eth;
    // Keyed tags (docs/security.md): with a key, every frame sent is tagged with `identity`
    // (the master's MAC, or its CAN station: the edge fills it in) and every frame received
    // must carry its sender's valid tag before anything of it is used.
    std::optional<proto::AuthKey> auth;
    drv::StationBytes identity;
    // The master's session nonce (random per run, drawn by the edge): with the module's own,
    // exchanged at CONFIGURE, it makes the session's keys (docs/protocol.md §3.7).
    proto::Nonce session_nonce{};
    // Start-up.
    std::optional<RobotDescription> robot;  // --robot: order and check the modules against it
    std::size_t expected_modules = 0;       // --modules (0: the robot file's count, or whatever answers)
    double discovery_window_s = 0.2;
    int discovery_attempts = 5;
    double management_timeout_s = 0.1;
    int management_retries = 3;
    std::uint16_t descriptor_chunk = 1024;
    // compact16: q̇ re-creation low-pass (correction 3, docs/vdc-math.md), clamped to 0.4·rate. A 24-bit
    // q step is 1.5e-6 rad, so even the raw quotient is only 1.5e-3 rad/s noisy at 1 kHz: a
    // high corner buys little noise and removes most of the filter's delay (2/ω_c = 0.8 ms
    // at 400 Hz against 3.2 ms at 100 Hz), which measured 3.4x → 1.6x of full32's RMS.
    double velocity_cutoff_hz = 400.0;
    PidGains pid;
    CtcGains ctc;
    // Output.
    std::string log_csv;
    std::string status_socket;  // non-empty: answer live status queries there (status_server.hpp)
    std::string json;
    bool console_statistics = true;  // at most one line per second on stderr
    bool verbose = true;             // start-up messages on stderr
    // Set (to the signal number) by a SIGINT/SIGTERM handler: the loop ends after the current
    // cycle and the arm is stopped. Read once per cycle (lock-free atomic).
    const std::atomic<int>* interrupt = nullptr;
    // Incremented by a SIGUSR1 handler: the operator asks a held arm to resume. Read once per cycle.
    const std::atomic<int>* resume = nullptr;
};

// exit_code 1: runtime failure (arm stopped, module lost); 2: bad command line or config.
class MasterError : public std::runtime_error {
public:
    MasterError(int exit_code, const std::string& what) : std::runtime_error(what), exit_code_(exit_code) {}
    int exit_code() const noexcept { return exit_code_; }

private:
    int exit_code_;
};

enum class StopKind { none, lost_a, lost_c, fault, following_error, interrupted };
struct CycleOutcome {
    StopKind stop = StopKind::none;
    int module = -1;               // 0-based index of the module that caused the stop
    std::uint32_t count = 0;       // consecutive missed replies (lost_*)
    std::uint32_t fault_bits = 0;  // fault
    bool fault_in_reply = false;   // fault: seen in the module's reply status (FAULT set, ENABLED clear), no report
    double error = 0.0;            // following_error: q_d − q of the module, rad
    int signal = 0;                // interrupted
    bool missed = false;           // the cycle overran its period
};

// Where the current cycle stands: waiting for its wake-up, collecting A, collecting C.
enum class CyclePhase : std::uint8_t { idle, a, c };

// Working memory of the control cycle. Allocate it once (it is large and Eigen-aligned).
struct MasterRuntime {
    drv::Address group{};
    std::size_t max_message_bytes = 1500;  // the transport's largest payload: B and D split by it
    bool one_package_per_message = false;  // CAN: a B and a D per module (MasterOptions::bus)
    proto::ProtocolConfig proto;
    std::uint16_t session = 1;
    Controller controller = Controller::vdc;
    std::size_t n = 0;
    std::uint32_t hold_cycles = 3;
    std::int64_t period_ns = 1'000'000;
    std::int64_t a_budget_ns = 350'000;
    std::int64_t c_budget_ns = 800'000;
    std::array<drv::Address, kMaxModules> station{};  // who answers for each position (MAC, or CAN node)

    ChainModel chain;
    ChainData chain_data;
    std::optional<Trajectory> trajectory;
    std::optional<PidLaw> pid;
    std::optional<CtcLaw> ctc;
    rt::SpscRing<CycleRecord>* ring = nullptr;

    // Cycle state.
    std::uint32_t cycle = 0;  // wire counter of the current period
    std::uint64_t cycles_run = 0;
    bool started = false;
    // Held: every module stopped; each cycle is the A exchange only (the bus stays alive and the
    // pose is measured), no B, no D (docs/master.md, "Recovery").
    bool held = false;
    double ramp_s = 0.0;  // > 0 after a resume: the trajectory's time warp (resume_ramp.hpp)
    std::int64_t t_start_ns = 0;  // programmed wake-up of the first cycle (trajectory t = 0)
    std::array<double, kMaxModules> q{};
    std::array<double, kMaxModules> qd{};
    std::array<JointSetpoint, kMaxModules> desired{};
    std::array<CommB, kMaxModules> b{};
    std::array<CommC, kMaxModules> c{};
    std::array<CommD, kMaxModules> d{};                            // vdc: projection torques D_k
    std::array<proto::JointTorqueCommand, kMaxModules> joint_torque{};  // ctc, pid: τ_k
    std::array<double, kMaxModules> tau{};
    std::array<double, kMaxModules> following_error{};  // limits.following_error of each position (rad)
    std::array<FilteredDerivative, kMaxModules> qd_filter{};
    ReplyTracker a_replies;
    ReplyTracker c_replies;
    int fault_module = -1;
    std::uint32_t fault_bits = 0;
    bool fault_in_reply = false;  // fault_module's fault came from its reply's status bits, not a report
    MasterCounters counters;
    CyclePhase phase = CyclePhase::idle;
    std::uint64_t max_cycles = 0;        // the run ends after this many cycles
    std::int64_t wake_ns = 0;            // programmed wake-up of the current (or next) cycle
    std::int64_t t_a_ns = 0, t_b_ns = 0;  // A request / first B handed to the edge
    CycleRecord rec{};                   // the current cycle's record
    std::array<std::uint8_t, kMaxModules> slot_state{};  // SlotState of each position after the last cycle
};

}  // namespace vdc::master
