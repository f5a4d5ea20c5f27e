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
        // On a lock-step arm each torque the drive applies is for the step the arm awaits
        // (LockstepTag::awaited_cycle): the arm steps when the last module's torque of the
        // master cycle is in, and a SYNC's sample waits for that step, at most an eighth of a
        // period (the SYNC goes a quarter period before the next A; the TPDOs must be in by
        // then), so every drive's sample of a cycle is of the same step.
        joint_.set_lockstep_tag(drv::LockstepTag::awaited_cycle);
        joint_.set_lockstep_read_wait(static_cast<std::int64_t>(0.125e9 * joint_.period_s()));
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
