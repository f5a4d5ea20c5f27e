// The device side of the CiA 402 power state machine (transitions 0-16 of CiA 402, 6.3.3), as
// a drive (or the drive simulator) runs it: controlwords move it, a fault moves it to fault
// reaction active, tick() does the automatic transitions (fault reaction active -> fault,
// quick stop active -> switch on disabled for quick stop option codes 0-4).
//
// Commands are decoded from the controlword's bits each time one is applied (level), the fault
// reset from the rising edge of bit 7. A fault reset is refused while the fault's cause persists.
#pragma once
#include <cstdint>

#include "vdcbus/canopen/cia402.hpp"

namespace vdc::canopen::cia402 {

enum class Command : std::uint8_t { none, shutdown, switch_on, enable_operation, disable_voltage, quick_stop, fault_reset };
const char* to_string(Command c) noexcept;
// The command a controlword gives, given the previous one (for the edge of bit 7).
Command decode_command(std::uint16_t controlword, std::uint16_t previous) noexcept;

class DevicePowerMachine {
public:
    // Transitions 0 and 1: initialisation done, switch on disabled.
    void power_on() noexcept;
    // A new controlword (RPDO or SDO write of 0x6040).
    void apply_controlword(std::uint16_t controlword) noexcept;
    // Transition 13 from any state but fault; `cause_persists` keeps fault reset from clearing it.
    void raise_fault(bool cause_persists = false) noexcept;
    void clear_fault_cause() noexcept { cause_persists_ = false; }
    // Automatic transitions; once per cycle (the simulator: per SYNC).
    void tick() noexcept;
    // Quick stop option code 0x605A: 0-4 end in switch on disabled, 5-8 stay in quick stop active.
    void set_quick_stop_option(std::int16_t code) noexcept { quick_stop_option_ = code; }

    State state() const noexcept { return state_; }
    std::uint16_t state_bits() const noexcept { return cia402::state_bits(state_); }
    // Torque may be applied only here (and with halt clear: the caller checks bit 8).
    bool operation_enabled() const noexcept { return state_ == State::operation_enabled; }
    std::uint16_t controlword() const noexcept { return last_cw_; }
    std::uint64_t transitions() const noexcept { return transitions_; }
    std::uint64_t faults() const noexcept { return faults_; }

private:
    void go(State s) noexcept;

    State state_ = State::not_ready_to_switch_on;
    std::uint16_t last_cw_ = 0;
    std::int16_t quick_stop_option_ = 2;
    bool cause_persists_ = false;
    bool quick_stop_ticked_ = false;  // one tick in quick stop active: the stop is done
    std::uint64_t transitions_ = 0;
    std::uint64_t faults_ = 0;
};

}  // namespace vdc::canopen::cia402
