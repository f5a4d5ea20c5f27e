#include "segment_joint.hpp"

namespace vdc::drive_sim {

bool SegmentJoint::sample(double& position, double& velocity) noexcept {
    drv::JointReading r;
    if (!joint_.read(r)) return false;
    position = r.position;
    velocity = r.has_velocity ? r.velocity : 0.0;
    return true;
}

void SegmentJoint::actuate(bool power, bool brake, double torque) noexcept {
    if (!power) {
        if (enabled_) joint_.disable();
        enabled_ = false;
    } else if (!enabled_) {
        enabled_ = joint_.enable();
    }
    if (brake != brake_) {
        joint_.set_brake(brake);
        brake_ = brake;
    }
    tau_ = enabled_ && !brake ? torque : 0.0;
    if (enabled_) joint_.command_torque(tau_);
}

}  // namespace vdc::drive_sim
