// JointHardware over a CiA 402 servo drive on CANopen (classic CAN, SocketCAN), cyclic
// synchronous torque mode (0x6060 = 10). URI: cia402:IFACE:NODE_ID[:key=value...] (docs/canopen.md).
//
// Construction configures the drive and may block (before the module enables): NMT reset
// communication, wait for the boot-up, SDO: check device type 0x1000 (profile 402), set 0x6060
// = 10 and check 0x6061, read the rated torque 0x6076 (and 0x608F when the robot file gives no
// counts per revolution), map RPDO1/TPDO1/TPDO2 (canopen/cia402_pdo.hpp), disable the other
// PDOs, set the producer heartbeat 0x1017, NMT start, wait for the first operational heartbeat.
//
// After that no call blocks or allocates. The joint driver is the SYNC producer of its bus
// (one drive per bus: each module has its own). RPDO1 (controlword, target torque) is
// event-driven: the drive applies it when it arrives. With the cycle's period known
// (set_cycle_period(), which the module daemon calls at configuration), command_torque() at D
// sends RPDO1 and the SYNC goes on its own schedule, sync_lead before the next A is due (the
// last A plus a period): the drive samples there and its TPDO1/TPDO2 are in when read() at A
// picks them up, a sample sync_lead old instead of a period (docs/canopen.md, "Timing"). The
// daemon wakes for it (next_poll_ns()) and poll(false) sends it; an RPDO1 goes with it only
// when the power sequencer's controlword changed. Without a period (a driver used on its own)
// every command sends RPDO1 and a SYNC, and a cycle without a command gets them from the next
// read(). disable() and quick_stop() send their RPDO1 at once.
//
//   read()            drains the socket; the last TPDO sample in rad, rad/s
//   command_torque()  per mille of rated torque into RPDO1, for this cycle's SYNC
//   enable()          the power sequencer steps towards operation enabled over the next cycles
//   disable()         disable voltage (0x0000) at once: torque off
//   quick_stop()      quick stop (0x0002) at once: the drive's controlled stop
//   set_brake(true)   halt (controlword bit 8): CiA 402 has no brake command; the drive stops
//                     with zero torque and runs its holding brake itself (it engages it when it
//                     leaves operation enabled)
//   faults()          EMCY codes by class, a statusword fault, heartbeat loss or a non-
//                     operational heartbeat, CAN bus errors and failing sends (fault:: bits)
//   clear_faults()    latched bits cleared; a drive in fault gets a fault reset (rising edge of
//                     bit 7) over the next cycles, during which its fault is not reported
#pragma once
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>

#include "vdcbus/canopen/cia402.hpp"
#include "vdcbus/canopen/cia402_sequencer.hpp"
#include "vdcbus/canopen/emcy.hpp"
#include "vdcbus/canopen/frame.hpp"
#include "vdcbus/canopen/heartbeat_consumer.hpp"
#include "vdcbus/canopen/si_scaling.hpp"
#include "vdcbus/core/module_descriptor.hpp"
#include "vdcbus/drivers/can_transport.hpp"
#include "vdcbus/drivers/joint_hardware.hpp"

namespace vdc::drv {

struct Cia402Params {
    std::string interface;  // e.g. can0
    std::uint8_t node = 1;  // CANopen node id 1..127
    // From the robot file's drive.scaling; counts_per_revolution 0: read 0x608F from the drive;
    // rated_torque 0: read 0x6076 (else the file's value is used and a mismatch is logged).
    canopen::Cia402Scaling scaling{0, 1, 0, 1, 0};
    std::int64_t heartbeat_timeout_ns = 100'000'000;  // consumer time: no heartbeat this long = lost
    std::uint16_t heartbeat_producer_ms = 20;         // written to 0x1017
    std::int64_t boot_timeout_ns = 2'000'000'000;     // NMT reset communication -> boot-up
    std::int64_t sdo_timeout_ns = 100'000'000;
    std::int64_t enable_timeout_ns = 1'000'000'000;   // enable() -> operation enabled
    std::int64_t fault_reset_hold_ns = 50'000'000;    // bit 7 held high per try (3 tries)
    std::int64_t sync_lead_ns = 0;  // SYNC this long before the next A; 0: a quarter period (at most half)
};

// cia402:IFACE:NODE_ID[:heartbeat_timeout_ms=N][:heartbeat_ms=N][:boot_timeout_ms=N]
// [:sdo_timeout_ms=N][:enable_timeout_ms=N][:sync_lead_us=N] → params (scaling left as it is).
// Throws JointUriError naming the field and the allowed range.
Cia402Params parse_cia402_args(std::string_view args);
// The robot file's drive scaling in the canopen core's struct.
canopen::Cia402Scaling to_cia402_scaling(const DriveScaling& s) noexcept;

struct Cia402Counters {
    std::uint64_t cycles = 0;            // read() calls
    std::uint64_t syncs = 0;
    std::uint64_t rpdos = 0;
    std::uint64_t keepalive_syncs = 0;   // without a period: SYNCs sent by read() for a cycle without a command
    std::uint64_t brake_release_resends = 0;  // second RPDO1s of a cycle: the brake let go after its command
    std::uint64_t tpdo1 = 0;
    std::uint64_t tpdo2 = 0;
    std::uint64_t emcys = 0;
    std::uint64_t heartbeats = 0;
    std::uint64_t send_errors = 0;
    std::uint64_t bus_error_frames = 0;
    std::uint64_t fault_resets = 0;      // clear_faults() that started a fault reset
    std::uint64_t other_frames = 0;      // SDO responses and the like during operation
    std::uint64_t repeated_samples = 0;  // read()s that found no TPDO1 since the last: its SYNC's answer was late
    std::int64_t max_frame_wait_ns = 0;  // longest a frame waited in the socket (its kernel stamp to its poll)
    std::int64_t max_frame_wait_ns_negative = 0;
};

class Cia402Joint final : public JointHardware {
public:
    static constexpr std::int64_t kNever = INT64_MAX;
    // Opens a classic-CAN SocketCAN socket on params.interface and configures the drive.
    // Throws JointOpenError with what failed (transport, no boot-up, an SDO abort and its text,
    // not a CiA 402 drive, mode 10 not confirmed, bad scaling).
    explicit Cia402Joint(const Cia402Params& params);
    // The same over any transport carrying classic CAN frames (tests: an in-process drive).
    Cia402Joint(std::unique_ptr<Transport> transport, const Cia402Params& params);
    ~Cia402Joint() override;  // disable voltage, then NMT enter pre-operational
    Cia402Joint(const Cia402Joint&) = delete;
    Cia402Joint& operator=(const Cia402Joint&) = delete;

    bool read(JointReading& out) noexcept override;
    bool command_torque(double torque) noexcept override;
    bool enable() noexcept override;
    void disable() noexcept override;
    void set_brake(bool engaged) noexcept override;
    FaultBits faults() const noexcept override;
    void clear_faults() noexcept override;
    void poll(bool readable) noexcept override;
    void set_cycle_period(std::int64_t period_ns) noexcept override;
    std::int64_t next_poll_ns() const noexcept override;
    // The socket while no period is known (frames come any time: the daemon wakes for them);
    // -1 once it is: the frames of a cycle come after its SYNC, and read() at A and the SYNC's
    // poll(false) take them, so waking for each TPDO and heartbeat would only cost wake-ups.
    int wait_fd() const noexcept override { return period_ns_ > 0 ? -1 : t_->wait_fd(); }
    std::string diagnostics() const override;

    void quick_stop() noexcept;

    const Cia402Counters& counters() const noexcept { return c_; }
    std::uint16_t statusword() const noexcept { return statusword_; }
    canopen::cia402::State drive_state() const noexcept { return canopen::cia402::decode_state(statusword_); }
    const canopen::cia402::PowerSequencer& sequencer() const noexcept { return seq_; }
    const canopen::Emcy& last_emcy() const noexcept { return last_emcy_; }
    const canopen::HeartbeatConsumer& heartbeat() const noexcept { return hb_; }
    const canopen::Cia402Scaling& scaling() const noexcept { return p_.scaling; }  // after configuration
    const Cia402Params& params() const noexcept { return p_; }
    const std::string& device_name() const noexcept { return device_name_; }
    std::uint16_t max_torque_per_mille() const noexcept { return max_torque_; }
    Transport& transport() noexcept { return *t_; }

    // The fault bits of an EMCY error code (docs/canopen.md has the table).
    static FaultBits fault_bits_of_emcy(std::uint16_t code) noexcept;

private:
    void configure();
    void on_frame(const canopen::Frame& f, std::int64_t now) noexcept;
    void poll_rx() noexcept;
    void send_rpdo1(std::uint16_t cw) noexcept;   // RPDO1 with this controlword and the target
    void send_rpdo(std::int64_t now) noexcept;    // RPDO1 with the sequencer's controlword
    void send_cycle(std::int64_t now) noexcept;   // RPDO1 with the sequencer's controlword, SYNC
    void send_now(std::int64_t now) noexcept;     // what a change must send at once: RPDO1 (+ SYNC without a period)
    std::int64_t sync_lead_ns() const noexcept;
    void send(const canopen::Frame& f) noexcept;
    FaultBits live_faults(std::int64_t now) const noexcept;
    bool heartbeat_lost(std::int64_t now) const noexcept;  // silent for the timeout while we listened
    const char* link_loss_cause(std::int64_t now) const noexcept;  // nullptr: the link is up
    void check_bus_errors() noexcept;

    Cia402Params p_;
    std::unique_ptr<Transport> t_;
    CanTransport* can_ = nullptr;  // t_ when it is SocketCAN: its error frames
    canopen::cia402::PowerSequencer seq_;
    canopen::HeartbeatConsumer hb_;
    std::string device_name_;
    std::uint16_t max_torque_ = 0;  // 0x6072, 0 = unknown

    // The last sample.
    std::uint16_t statusword_ = 0;
    std::int32_t position_ = 0;
    std::int32_t velocity_ = 0;
    std::int16_t torque_actual_ = 0;
    std::uint64_t sample_ = 0;        // TPDO1s received
    std::uint64_t velocity_sample_ = 0;  // sample_ when TPDO2 last came
    std::uint64_t last_read_sample_ = 0;  // sample_ at the last read()

    std::int16_t target_ = 0;       // per mille, sent with every RPDO1
    bool halt_ = true;              // brake engaged: the power-on state
    bool enable_requested_ = false;
    bool synced_this_cycle_ = false;     // without a period: this cycle's SYNC went
    bool commanded_this_cycle_ = false;  // with a period: this cycle's RPDO1 with a torque went
    std::int64_t period_ns_ = 0;         // the cycle's period; 0: not known (SYNC with each RPDO1)
    std::int64_t next_sync_ns_ = kNever;
    std::uint16_t last_controlword_sent_ = 0xFFFF;
    bool operational_ = false;      // configuration done: PDOs run
    bool reset_in_progress_ = false;
    FaultBits latched_ = fault::none;
    FaultBits drive_fault_bits_ = fault::drive_internal;  // what the drive's fault state means (its EMCY)
    canopen::Emcy last_emcy_{};
    unsigned failed_sends_in_row_ = 0;
    std::uint64_t seen_error_frames_ = 0;
    std::int64_t last_poll_ns_ = 0;        // when poll_rx() last ran
    bool polled_on_readable_ = false;      // the daemon calls poll(true) when the socket is readable
    bool drained_by_daemon() const noexcept { return polled_on_readable_ && period_ns_ == 0; }
    std::int64_t listening_since_ns_ = 0;  // polled without a long gap since then
    // Why the link was first counted lost, and when (for diagnostics()).
    mutable const char* first_link_loss_ = nullptr;
    mutable std::int64_t first_link_loss_ns_ = 0;
    mutable std::int64_t first_link_loss_silence_ns_ = 0, first_link_loss_listening_ns_ = 0;
    Cia402Counters c_;
};

}  // namespace vdc::drv
