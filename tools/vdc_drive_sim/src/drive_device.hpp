// The device side of a CiA 402 drive in cyclic synchronous torque mode, I/O-free: frames and
// the time come in (on_frame, poll), frames to send go out through an Outbox. Composed of the
// canopen core's parts: NMT slave with boot-up and heartbeat producer, SDO server over the
// drive's dictionary, PDOs by their mapping, the device power state machine, EMCY.
//
// At each SYNC the drive advances its joint by the time since it last did, samples it, and
// sends its TPDOs (transmission type 1..240). RPDO1's controlword and target torque act at the
// next SYNC, after its sample, when RPDO1 is synchronous (1..240), or when it arrives when it is
// event-driven (254/255: this project's mapping). Controlwords written by SDO act at once.
//
// Torque reaches the joint only in operation enabled, mode 10 (0x6061), halt (bit 8) clear; a
// target beyond max torque (0x6072) is clipped (statusword bit 11) and, held for
// over_torque_cycles SYNCs, raises EMCY 0x8311 "excess torque" and a fault. A joint sample that
// is not valid (the virtual arm stopped) raises EMCY 0x7305, the encoder's fault.
#pragma once
#include <array>
#include <cstdint>

#include "drive_config.hpp"
#include "joint_model.hpp"
#include "vdcbus/canopen/cia402_device.hpp"
#include "vdcbus/canopen/frame.hpp"
#include "vdcbus/canopen/nmt.hpp"
#include "vdcbus/canopen/object_dictionary.hpp"
#include "vdcbus/canopen/sdo_server.hpp"

namespace vdc::drive_sim {

// Frames to send after one input. A SYNC gives at most 4 TPDOs and an EMCY.
struct Outbox {
    std::array<canopen::Frame, 8> frames{};
    std::size_t size = 0;
    std::uint64_t overflows = 0;
    void push(const canopen::Frame& f) noexcept {
        if (size < frames.size()) frames[size++] = f;
        else ++overflows;
    }
    void clear() noexcept { size = 0; }
};

struct DriveCounters {
    std::uint64_t frames = 0;       // frames handed in
    std::uint64_t syncs = 0;
    std::uint64_t rpdos = 0;
    std::uint64_t rpdo_length_errors = 0;
    std::uint64_t tpdos = 0;
    std::uint64_t nmt_commands = 0;
    std::uint64_t boot_ups = 0;
    std::uint64_t heartbeats = 0;
    std::uint64_t emcys = 0;
    std::uint64_t faults = 0;
    std::uint64_t fault_resets = 0;
    std::uint64_t torque_clipped = 0;  // SYNCs whose target was beyond max torque
    std::uint64_t sync_timeouts = 0;
    std::uint64_t sensor_errors = 0;   // SYNCs whose joint sample was invalid
    std::uint16_t last_emcy_code = 0;
    std::int16_t target_torque = 0;    // per mille, last applied target (after clipping)
    std::int16_t torque_actual = 0;    // per mille, what the joint got
    double applied_torque_nm = 0.0;    // N·m at the joint
    std::int32_t position = 0;         // increments
    std::uint16_t statusword = 0;
};

class DriveDevice {
public:
    DriveDevice(const DriveConfig& config, JointModel& joint);
    DriveDevice(const DriveDevice&) = delete;
    DriveDevice& operator=(const DriveDevice&) = delete;

    // Power-on: initialisation, boot-up message, pre-operational, switch on disabled.
    void power_on(std::int64_t now_ns, Outbox& out);
    void on_frame(const canopen::Frame& f, std::int64_t now_ns, Outbox& out);
    // Timers: heartbeat, SDO server timeout, SYNC watchdog, pending faults. Call at least
    // every millisecond.
    void poll(std::int64_t now_ns, Outbox& out);
    // The latest time poll() must run again: the next heartbeat, an SDO transfer's timeout, the
    // SYNC watchdog (frames wake the drive anyway).
    std::int64_t next_poll_ns(std::int64_t now_ns) const noexcept;
    // A fault from outside (a test, a signal, object 0x2000): EMCY `code`, fault reaction.
    // `persists`: a fault reset is refused until clear_fault_cause().
    void raise_fault(std::uint16_t code, Outbox& out, bool persists = false);
    void clear_fault_cause() noexcept { power_.clear_fault_cause(); }

    canopen::ObjectDictionary& dictionary() noexcept { return od_; }
    const canopen::ObjectDictionary& dictionary() const noexcept { return od_; }
    canopen::NmtState nmt_state() const noexcept { return nmt_.state(); }
    canopen::cia402::State power_state() const noexcept { return power_.state(); }
    const DriveCounters& counters() const noexcept { return c_; }
    const canopen::SdoServerCounters& sdo_counters() const noexcept { return sdo_.counters(); }
    const DriveConfig& config() const noexcept { return cfg_; }

private:
    canopen::AbortCode on_write(const canopen::ObjectEntry& e, std::span<const std::uint8_t> d);
    void reset(bool application, std::int64_t now_ns, Outbox& out);
    void on_sync(std::int64_t now_ns, Outbox& out);
    void act(Outbox& out, bool at_sync);            // the last RPDO on the power stage and the joint
    void advance_joint(std::int64_t now_ns) noexcept;  // the joint, by the time since it last was
    bool rpdo_event_driven() const noexcept;        // RPDO1's transmission type is 254/255
    void apply_controlword(std::uint16_t cw, Outbox& out);
    void update_statusword() noexcept;
    void emit_emcy(std::uint16_t code, Outbox& out);

    DriveConfig cfg_;
    JointModel& joint_;
    canopen::ObjectDictionary od_;
    canopen::SdoServer sdo_;
    canopen::NmtSlave nmt_;
    canopen::cia402::DevicePowerMachine power_;
    DriveCounters c_;
    std::int64_t last_sync_ns_ = -1;
    std::int64_t last_advance_ns_ = -1;
    bool acted_power_ = false;             // operation enabled when act() last ran
    std::uint64_t sync_count_ = 0;
    unsigned over_torque_run_ = 0;
    bool internal_limit_ = false;
    bool rpdo_writing_ = false;            // the write hook is storing an RPDO (acts at SYNC)
    bool sdo_controlword_ = false;         // an SDO wrote 0x6040: apply it after the response
    std::uint16_t pending_fault_ = 0;      // 0x2000 written: raise after the SDO response
};

}  // namespace vdc::drive_sim
