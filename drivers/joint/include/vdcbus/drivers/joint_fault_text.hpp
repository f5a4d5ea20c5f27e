// Names of a joint's fault bits (joint_hardware.hpp), for logs and diagnostics: "communication",
// "encoder|over_current", "none" for 0.
#pragma once
#include <string>

#include "vdcbus/drivers/joint_hardware.hpp"

namespace vdc::drv {

std::string joint_fault_text(FaultBits bits);

}  // namespace vdc::drv
