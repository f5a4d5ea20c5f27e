// Exact comparison of a descriptor read from a module with the robot file's entry. Pure.
#pragma once
#include <optional>
#include <string>

#include "vdcbus/core/module_descriptor.hpp"

namespace vdc::master {

// The robot-file key of the first field that differs (e.g. "proximal_link.mass",
// "joint_frame.xyz[2]"), with both values, or nullopt if every field is bit-for-bit equal.
std::optional<std::string> first_difference(const ModuleDescriptor& from_module, const ModuleDescriptor& from_file);

}  // namespace vdc::master
