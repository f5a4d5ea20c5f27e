// A JointHardware for tests: the reading is whatever the test (or a plant) puts in
// `reading`, the commanded torque lands in `torque`, faults are set by hand. It follows the
// interface's contract: no torque unless enabled, no enable with a fault, zero on disable.
#pragma once
#include "vdcbus/drivers/joint_hardware.hpp"

namespace vdc::test {

class FakeJoint final : public drv::JointHardware {
public:
    drv::JointReading reading{0.3, 0.5, true, 1};
    bool read_ok = true, enabled = false, brake = true;
    double torque = 0.0;
    int commands = 0;  // accepted torque commands
    drv::FaultBits fault_bits = 0;   // latched: clear_faults() acknowledges them
    drv::FaultBits persistent = 0;   // the cause is still there: clear_faults() cannot clear
    std::int64_t period_ns = 0;      // what set_cycle_period() was told
    std::int64_t watchdog_ns = 0;    // what set_command_watchdog() was told
    std::int64_t poll_at = INT64_MAX;  // next_poll_ns()

    bool read(drv::JointReading& out) noexcept override {
        if (!read_ok) return false;
        out = reading;
        return true;
    }
    bool command_torque(double t) noexcept override {
        if (!enabled) return false;
        torque = t;
        ++commands;
        return true;
    }
    bool enable() noexcept override {
        if (faults() != 0) return false;
        enabled = true;
        return true;
    }
    void disable() noexcept override {
        enabled = false;
        torque = 0.0;
    }
    void set_brake(bool engaged) noexcept override { brake = engaged; }
    drv::FaultBits faults() const noexcept override { return fault_bits | persistent; }
    void clear_faults() noexcept override { fault_bits = 0; }
    void set_cycle_period(std::int64_t p) noexcept override { period_ns = p; }
    void set_command_watchdog(std::int64_t ns) noexcept override { watchdog_ns = ns; }
    std::int64_t next_poll_ns() const noexcept override { return poll_at; }
};

}  // namespace vdc::test
