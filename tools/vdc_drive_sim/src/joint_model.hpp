// What the simulated drive's power stage acts on: one joint, in SI units at the joint. At a
// SYNC the drive calls advance() by the time since it last did (with the torque last
// actuated), then sample() for the TPDOs; whenever an RPDO acts (at that SYNC, after the
// sample, or on its arrival if it is event-driven), advance() up to then and actuate() with
// the torque from now on.
#pragma once

namespace vdc::drive_sim {

class JointModel {
public:
    virtual ~JointModel() = default;
    // Time since the previous advance() passed with the torque last actuated.
    virtual void advance(double dt_s) noexcept = 0;
    // Position (rad) and velocity (rad/s) now; false: the sensor has no valid sample.
    virtual bool sample(double& position, double& velocity) noexcept = 0;
    // From now on: power stage on or off, holding brake engaged or not, torque (N·m). With the
    // power off or the brake engaged the joint gets no torque.
    virtual void actuate(bool power, bool brake, double torque) noexcept = 0;
    // The torque the joint last received (N·m), for the counters.
    virtual double applied_torque() const noexcept = 0;
};

// A joint of its own: a rigid inertia with viscous and Coulomb friction, integrated at each
// SYNC (semi-implicit Euler in 1 ms substeps). Coulomb friction sticks at rest while the torque
// does not overcome it; an engaged brake holds the joint where it is.
struct OwnJointParams {
    double inertia = 0.05;    // kg·m² at the joint (> 0)
    double viscous = 0.1;     // N·m·s/rad (>= 0)
    double coulomb = 0.0;     // N·m (>= 0)
    double position = 0.0;    // initial, rad
};

class OwnJoint final : public JointModel {
public:
    explicit OwnJoint(const OwnJointParams& p) : p_(p), q_(p.position) {}
    void advance(double dt_s) noexcept override;
    bool sample(double& position, double& velocity) noexcept override {
        position = q_;
        velocity = qd_;
        return true;
    }
    void actuate(bool power, bool brake, double torque) noexcept override;
    double applied_torque() const noexcept override { return tau_; }

private:
    OwnJointParams p_;
    double q_ = 0.0, qd_ = 0.0;
    double tau_ = 0.0;
    bool brake_ = true;
};

}  // namespace vdc::drive_sim
