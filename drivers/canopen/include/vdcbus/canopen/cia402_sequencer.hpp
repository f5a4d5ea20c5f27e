// The host side of the CiA 402 power state machine: from the statusword the drive last sent to
// the controlword to send next, one step per cycle, towards a target (operation enabled,
// disabled, quick stop). IgH-style: a state, a retry count and a start time, exec() per cycle.
//
//   switch on disabled --shutdown 0x0006--> ready to switch on --switch on 0x0007--> switched on
//   --enable operation 0x000F--> operation enabled
//   fault --0x0000, then 0x0080 (rising edge of bit 7)--> switch on disabled
//
// A fault is reset only when asked (request_fault_reset): bit 7 is held high for
// fault_reset_hold, and the edge is repeated up to fault_reset_retries times while the drive
// stays in fault.
#pragma once
#include <cstdint>

#include "vdcbus/canopen/cia402.hpp"

namespace vdc::canopen::cia402 {

enum class Target : std::uint8_t { disabled, operation_enabled, quick_stop };
const char* to_string(Target t) noexcept;

enum class Progress : std::uint8_t {
    idle,         // target disabled and reached, or nothing requested
    in_progress,  // stepping towards the target
    reached,
    timed_out,    // operation enabled not reached within enable_timeout: the drive refuses
};

struct SequencerOptions {
    std::int64_t enable_timeout_ns = 1'000'000'000;
    std::int64_t fault_reset_hold_ns = 50'000'000;
    unsigned fault_reset_retries = 3;
};

class PowerSequencer {
public:
    explicit PowerSequencer(SequencerOptions o = {}) : o_(o) {}

    void request(Target t, std::int64_t now_ns) noexcept;
    void request_fault_reset(std::int64_t now_ns) noexcept;
    // The controlword for this cycle, from the statusword last received. `halt` sets bit 8
    // while operation is enabled (the drive then holds the motor at zero torque).
    std::uint16_t exec(std::uint16_t statusword, bool halt, std::int64_t now_ns) noexcept;

    Target target() const noexcept { return target_; }
    Progress progress() const noexcept { return progress_; }
    State state() const noexcept { return state_; }  // as of the last exec
    bool fault_reset_pending() const noexcept { return reset_ != Reset::none; }
    bool fault_reset_failed() const noexcept { return reset_failed_; }
    std::uint16_t last_controlword() const noexcept { return last_cw_; }

private:
    enum class Reset : std::uint8_t { none, low, high };

    std::uint16_t towards_target(State s) const noexcept;

    SequencerOptions o_;
    Target target_ = Target::disabled;
    Progress progress_ = Progress::idle;
    State state_ = State::unknown;
    std::int64_t target_since_ns_ = 0;
    Reset reset_ = Reset::none;
    unsigned reset_retries_ = 0;
    std::int64_t reset_since_ns_ = 0;
    bool reset_failed_ = false;
    std::uint16_t last_cw_ = cw::cmd_disable_voltage;
};

}  // namespace vdc::canopen::cia402
