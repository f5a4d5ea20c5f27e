// Exact, field-by-field comparison of two module descriptors (pure). Used twice: at start-up a
// descriptor read from a module must equal the robot file's entry; in recovery a spare must
// match the module it replaces in kinematics and limits (docs/master.md, "Recovery").
#pragma once
#include <optional>
#include <string>
#include <vector>

#include "vdcbus/core/module_descriptor.hpp"

namespace vdc::master {

// What a field belongs to. The master's kinematics (Steps 2 and 6) and every module's safety
// checks depend on kinematics and limits; dynamics are each module's own (Steps 4 and 8).
enum class FieldGroup { name, kinematics, dynamics, limits };
const char* to_string(FieldGroup g);

struct FieldDifference {
    std::string key;  // robot-file key, e.g. "joint_frame.xyz[2]", "proximal_link.mass"
    FieldGroup group = FieldGroup::kinematics;
    std::string a, b;  // both values as text (shortest round-trip form: exact)
};

// Every field that differs between a and b, in robot-file order.
std::vector<FieldDifference> differences(const ModuleDescriptor& a, const ModuleDescriptor& b);

// The robot-file key of the first field that differs (e.g. "proximal_link.mass",
// "joint_frame.xyz[2]"), with both values, or nullopt if every field is bit-for-bit equal.
std::optional<std::string> first_difference(const ModuleDescriptor& from_module, const ModuleDescriptor& from_file);

}  // namespace vdc::master
