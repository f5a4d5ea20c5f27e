#include "vdcbus/drivers/joint_fault_text.hpp"

#include <iterator>

namespace vdc::drv {

std::string joint_fault_text(FaultBits bits) {
    // Bit i of joint_hardware.hpp's fault:: constants.
    static constexpr const char* names[] = {"encoder",       "over_current",   "over_temperature", "position_limit",
                                            "communication", "missed_command", "drive_internal"};
    std::string s;
    for (unsigned i = 0; i < 32; ++i) {
        if ((bits & (1u << i)) == 0) continue;
        if (!s.empty()) s += '|';
        s += i < std::size(names) ? std::string(names[i]) : "bit" + std::to_string(i);
    }
    return s.empty() ? "none" : s;
}

}  // namespace vdc::drv
