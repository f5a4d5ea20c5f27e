// The virtual arm's physics: a MuJoCo model of a RobotDescription (mjcf_model.hpp) that takes
// joint torques and advances one control period at a time.
//
// The plant consumes the commanded joint torque τ as
//     M(q) q̈ + C(q, q̇) q̇ + G(q) + I_m q̈ + k_c sign(q̇) + k_v q̇ + c = τ
// (seed eq. 21's θ_k = [I_m, k_c, k_v, c]): I_m is MuJoCo's armature, k_v its damping, k_c its
// frictionloss (a dry-friction constraint: it sticks at q̇ = 0 instead of chattering like
// sign()), and c enters as qfrc_applied = τ - c.
#pragma once
#include <Eigen/Core>
#include <string>
#include <vector>

#include "vdcbus/drivers/drive_torque.hpp"
#include "vdcbus/drivers/elastic_joint.hpp"
#include "vdcbus/drivers/mjcf_model.hpp"
#include "vdcbus/drivers/plant_effects.hpp"
#include "vdcbus/robot/robot_description.hpp"

struct mjModel_;
struct mjData_;

namespace vdc::drv {

struct SimArmOptions {
    double control_period_s = 1e-3;
    int substeps = 1;  // MuJoCo steps per control period (timestep = period / substeps)
    Integrator integrator = Integrator::rk4;
    // An engaged brake holds its joint exactly where it caught it: during each substep the
    // joint carries this much extra armature (kg·m², so the other joints feel a locked joint:
    // it accelerates by |τ| / brake_armature), and after it position and velocity are reset.
    double brake_armature = 1e4;
    // The plant's non-ideal effects (plant_effects.hpp); SimArm applies the drive's and the
    // joint's (lag, ripple, saturation of the output, extra friction, elasticity), SimServer the
    // sensors'. All off: the ideal plant, stepped exactly as without them.
    PlantEffects plant = {};
};

class SimArm {
public:
    // `truth` = the parameters the physics uses (perturbed or not). std::runtime_error with
    // MuJoCo's message if the model does not compile (e.g. an inertia that violates I1 ≤ I2+I3).
    SimArm(const RobotDescription& truth, const SimArmOptions& options);
    ~SimArm();
    SimArm(const SimArm&) = delete;
    SimArm& operator=(const SimArm&) = delete;

    int joints() const noexcept { return n_; }
    double time() const noexcept;
    double timestep() const noexcept;
    const std::string& mjcf() const noexcept { return mjcf_; }
    const mjModel_* model() const noexcept { return m_; }

    void set_state(const Eigen::VectorXd& q, const Eigen::VectorXd& qd);
    double position(int k) const noexcept;
    double velocity(int k) const noexcept;
    Eigen::VectorXd positions() const;
    Eigen::VectorXd velocities() const;

    void set_brake(int k, bool engaged) noexcept;
    bool brake(int k) const noexcept { return braked_[static_cast<std::size_t>(k)] != 0; }

    // One control period with the commanded joint torques tau[0..n-1] held constant. With drive
    // effects, per substep h: the current loop's lag gives the mean delivered torque over h,
    // the ripple multiplies it at the substep's motor angle, and the drive limit clips it;
    // that torque drives the joint (rigid) or the motor (elastic). No allocation.
    void step_period(const double* tau) noexcept;

    const PlantEffects& plant() const noexcept { return plant_; }
    bool drive_effects() const noexcept { return drive_; }
    // The torque the drive delivers at the end of the last period (after lag, ripple and
    // saturation; without drive effects: the last command), one per joint.
    const double* applied_torques() const noexcept { return applied_.data(); }
    // Its mean over the last period (the joint's impulse / period; the command without effects).
    double mean_applied_torque(int k) const noexcept { return mean_applied_[static_cast<std::size_t>(k)]; }
    // The drive was switched off (disabled, watchdog): the current is gone at once, no lag.
    void cut_drive(int k) noexcept { lag_[static_cast<std::size_t>(k)].torque = 0.0; }
    // What the encoder on the motor shaft sees, joint-referred: the motor side of an elastic
    // joint, else the joint itself.
    double sensor_position(int k) const noexcept;
    double sensor_velocity(int k) const noexcept;
    // Elastic joints: max over joints of sqrt(k (1/J_m + 1/J_l)) with J_l the link's diagonal
    // of the mass matrix at the current state, rad/s (0 when rigid). The highest resonance the
    // substep must resolve.
    double elastic_frequency_bound();

    // The torque the plant needs for q̈ at (q, q̇): the left-hand side above, with k_c sign(q̇)
    // added analytically (MuJoCo's inverse dynamics treats frictionloss as a constraint).
    Eigen::VectorXd inverse_dynamics(const Eigen::VectorXd& q, const Eigen::VectorXd& qd,
                                     const Eigen::VectorXd& qdd);
    // q̈ under torques tau at (q, q̇) (MuJoCo forward dynamics, brakes as they are now).
    Eigen::VectorXd forward_acceleration(const Eigen::VectorXd& q, const Eigen::VectorXd& qd,
                                         const Eigen::VectorXd& tau);
    // Energy of the current state, J: gravity's potential (zero at the base origin) and the
    // kinetic energy including the rotors (½ q̇ᵀ (M + diag I_m) q̇).
    struct Energy {
        double potential = 0.0;
        double kinetic = 0.0;
        double total() const { return potential + kinetic; }
    };
    Energy energy();

private:
    void check_size(const Eigen::VectorXd& v, const char* what) const;
    void step_with_effects(const double* tau) noexcept;

    std::string mjcf_;
    mjModel_* m_ = nullptr;
    mjData_* d_ = nullptr;
    int n_ = 0;
    int substeps_ = 1;
    double brake_armature_ = 0.0;
    std::vector<double> offset_;         // c_k
    std::vector<double> coulomb_;        // k_c
    std::vector<double> armature_;       // I_m as in the file (without a brake)
    std::vector<unsigned char> braked_;
    std::vector<double> held_;           // where each brake caught its joint
    PlantEffects plant_;
    bool drive_ = false;                 // plant_.drive_effects()
    std::vector<double> limit_;          // limits.torque (≤ 0: none)
    std::vector<CurrentLoopLag> lag_;
    std::vector<MotorSide> motor_;       // elastic joints' motor side
    std::vector<double> motor_inertia_;  // J_m (the file's rotor inertia), elastic joints
    std::vector<double> applied_, mean_applied_, substep_torque_;
    std::vector<double> link_q_;  // elastic joints: the link's angle at the substep's start
    std::vector<double> damper_;  // and the damper's torque on it over the substep
};

}  // namespace vdc::drv
