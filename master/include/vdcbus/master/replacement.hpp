// Whether a module may take the place of one that was lost (pure; docs/master.md, "Recovery").
//
// The master's Steps 2 and 6 use each module's kinematics, and the modules' safety checks
// their limits: a spare must match the module it replaces in both, bit for bit (a spare with
// another link length would make every B wrong). Its dynamics may differ: they are the spare's
// own nominal parameters, used by its own Steps 4 and 8 (and adapted there). Its serial number
// and name may differ too; both are logged.
#pragma once
#include <optional>
#include <string>
#include <vector>

#include "vdcbus/core/module_descriptor.hpp"
#include "vdcbus/master/descriptor_compare.hpp"

namespace vdc::master {

struct ReplacementVerdict {
    // The first kinematics or limits field that differs (key, the lost module's value, the
    // spare's): the spare is refused. nullopt: accepted.
    std::optional<FieldDifference> refused_by;
    std::vector<std::string> dynamics_changed;  // keys of the dynamics fields that differ
    bool accepted() const { return !refused_by.has_value(); }
};

ReplacementVerdict check_replacement(const ModuleDescriptor& lost, const ModuleDescriptor& spare);

}  // namespace vdc::master
