#include "vdcbus/master/replacement.hpp"

namespace vdc::master {

ReplacementVerdict check_replacement(const ModuleDescriptor& lost, const ModuleDescriptor& spare) {
    ReplacementVerdict v;
    for (auto& d : differences(lost, spare)) {
        if (d.group == FieldGroup::dynamics) {
            v.dynamics_changed.push_back(d.key);
        } else if ((d.group == FieldGroup::kinematics || d.group == FieldGroup::limits) && !v.refused_by) {
            v.refused_by = std::move(d);
        }
    }
    return v;
}

}  // namespace vdc::master
