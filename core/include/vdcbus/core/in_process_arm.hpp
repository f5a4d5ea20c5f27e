// The distributed law run in one process: the master-side and module-side code of the
// daemons, with Communications A-D passed as values instead of frames. vdc-dynamics and the
// exactness tests use it; nothing here is a second, centralised formula.
#pragma once
#include <span>
#include <vector>

#include "vdcbus/core/communication.hpp"
#include "vdcbus/core/control_gains.hpp"
#include "vdcbus/core/master_law.hpp"
#include "vdcbus/core/module_descriptor.hpp"
#include "vdcbus/core/module_law.hpp"

namespace vdc {

struct InProcessArm {
    ChainModel chain;
    ChainData chain_data;
    std::vector<ModuleModel> module_models;
    std::vector<ModuleData> module_data;
    std::vector<CommA> a;
    std::vector<CommB> b;
    std::vector<CommC> c;
    std::vector<CommD> d;
    std::vector<double> q, qd;  // what the master holds after Communication A
};

InProcessArm make_in_process_arm(std::span<const ModuleDescriptor> modules, const Vec3& gravity,
                                 const Pose& base_mount, const ControlGains& gains, double dt);

// One control cycle, Steps 1-8: the modules measure (q, q̇), the master computes B from
// the desired motion, modules answer C, the master sends D, each module returns τ_k.
// analytic = true sends the analytic accelerations in B (full32); false re-creates them.
void run_cycle(InProcessArm& arm, std::span<const double> q, std::span<const double> qd,
               std::span<const JointSetpoint> desired, bool analytic, double dt, std::span<double> tau);

}  // namespace vdc
