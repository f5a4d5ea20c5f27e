// The simulated drive backed by joint K of the MuJoCo virtual arm (vdc-sim-arm's shared
// segment, through SimulatedJoint as a module daemon would use it): the arm integrates the
// dynamics, the drive only passes torque down and samples the joint at each SYNC.
#pragma once
#include <string>

#include "joint_model.hpp"
#include "vdcbus/drivers/simulated_joint.hpp"

namespace vdc::drive_sim {

class SegmentJoint final : public JointModel {
public:
    // slot: 0-based (module K is slot K - 1). Throws std::runtime_error as SimulatedJoint does.
    SegmentJoint(const std::string& shm_name, unsigned slot) : joint_(shm_name, slot) {
        joint_.disable();
        joint_.set_brake(true);
        // On a lockstep arm the SYNC's sample waits for the step its torque completes. The arm
        // steps when every module's drive has its torque, and the SYNCs of a cycle reach the
        // drives one after the other (a module host sends them node by node): on a slow machine
        // the last comes well after a quarter period, the module's own read limit. Waiting
        // longer here delays only this drive's TPDOs, which the module reads at the next cycle's
        // A; giving up sends the state before the step, a whole period of delay.
        joint_.set_lockstep_read_wait(static_cast<std::int64_t>(0.75e9 * joint_.period_s()));
    }
    void advance(double) noexcept override {}  // the arm runs on its own clock
    bool sample(double& position, double& velocity) noexcept override;
    void actuate(bool power, bool brake, double torque) noexcept override;
    double applied_torque() const noexcept override { return tau_; }
    drv::SimulatedJoint& joint() noexcept { return joint_; }

private:
    drv::SimulatedJoint joint_;
    bool enabled_ = false;
    bool brake_ = true;
    double tau_ = 0.0;
};

}  // namespace vdc::drive_sim
