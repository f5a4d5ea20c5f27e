#include "vdcbus/drivers/joint_fault_text.hpp"

#include "vdcbus/support/bit_names.hpp"

namespace vdc::drv {

std::string joint_fault_text(FaultBits bits) {
    // Bit i of joint_hardware.hpp's fault:: constants.
    static constexpr const char* names[] = {"encoder",       "over_current",   "over_temperature", "position_limit",
                                            "communication", "missed_command", "drive_internal",   "command_watchdog"};
    return support::bit_names(bits, names);
}

}  // namespace vdc::drv
