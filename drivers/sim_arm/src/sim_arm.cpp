#include "vdcbus/drivers/sim_arm.hpp"

#include <mujoco/mujoco.h>

#include <cmath>
#include <algorithm>
#include <cstring>
#include <memory>
#include <stdexcept>

namespace vdc::drv {

SimArm::SimArm(const RobotDescription& truth, const SimArmOptions& options)
    : n_(static_cast<int>(truth.modules.size())), substeps_(options.substeps),
      brake_armature_(options.brake_armature), plant_(options.plant), drive_(options.plant.drive_effects()) {
    if (const std::string bad = check_plant(options.plant); !bad.empty()) throw std::invalid_argument(bad);
    if (options.substeps < 1 || options.substeps > 100)
        throw std::invalid_argument("substeps " + std::to_string(options.substeps) + " is outside 1..100");
    if (!(options.control_period_s > 0.0)) throw std::invalid_argument("control period must be > 0 s");
    // Drive effects that are model parameters go into the generated model (MuJoCo 2.2 takes
    // armature from the compiled model only: changing dof_armature afterwards has no effect).
    // The ideal plant's model is the truth's, unchanged.
    RobotDescription model = truth;
    if (drive_) {
        for (std::size_t k = 0; k < model.modules.size(); ++k) {
            auto& drive = model.modules[k].drive;
            // Friction the file does not know, in MuJoCo's own terms (damping and the
            // dry-friction constraint), so that it sticks at rest like the file's.
            drive.viscous += plant_.extra_viscous;
            drive.coulomb += plant_.extra_coulomb;
            if (plant_.elastic()) {
                if (!(drive.rotor_inertia > 0.0))
                    throw std::invalid_argument("--joint-stiffness needs a rotor inertia > 0 for the motor side; module " +
                                                std::to_string(k + 1) + " has none");
                // The rotor moves to the motor side; the link keeps the spring (jnt_stiffness
                // about qpos_spring = the motor's midpoint angle, below).
                drive.rotor_inertia = 0.0;
            }
        }
    }
    mjcf_ = robot_to_mjcf(model, {options.control_period_s / options.substeps, options.integrator});

    // Load from memory through MuJoCo's virtual file system: no temporary files.
    auto vfs = std::make_unique<mjVFS>();
    mj_defaultVFS(vfs.get());
    const char* fname = "vdcbus_arm.xml";
    if (mj_makeEmptyFileVFS(vfs.get(), fname, static_cast<int>(mjcf_.size())) != 0)
        throw std::runtime_error("MuJoCo: cannot create the in-memory model file");
    const int idx = mj_findFileVFS(vfs.get(), fname);
    std::memcpy(vfs->filedata[idx], mjcf_.data(), mjcf_.size());
    char err[1000] = "";
    m_ = mj_loadXML(fname, vfs.get(), err, sizeof err);
    mj_deleteVFS(vfs.get());
    if (!m_)
        throw std::runtime_error(std::string("MuJoCo rejected the model generated from robot '") + truth.name +
                                 "' (" + truth.source_file + "): " + err);
    if (m_->nv != n_) {
        const int nv = m_->nv;
        mj_deleteModel(m_);
        throw std::logic_error("generated model has " + std::to_string(nv) + " dofs, expected " + std::to_string(n_));
    }
    d_ = mj_makeData(m_);
    for (const auto& mod : truth.modules) {
        offset_.push_back(mod.drive.offset);
        coulomb_.push_back(mod.drive.coulomb);
        armature_.push_back(mod.drive.rotor_inertia);
    }
    braked_.assign(static_cast<std::size_t>(n_), 0);
    held_.assign(static_cast<std::size_t>(n_), 0.0);
    const auto n = static_cast<std::size_t>(n_);
    for (const auto& mod : truth.modules) limit_.push_back(mod.limits.torque);
    lag_.assign(n, CurrentLoopLag{plant_.current_lag_s, 0.0});
    motor_.assign(n, MotorSide{});
    motor_inertia_.assign(armature_.begin(), armature_.end());  // the file's rotor inertia
    applied_.assign(n, 0.0);
    mean_applied_.assign(n, 0.0);
    substep_torque_.assign(n, 0.0);
    link_q_.assign(n, 0.0);
    damper_.assign(n, 0.0);
    if (drive_) {
        for (int k = 0; k < n_; ++k) {
            coulomb_[static_cast<std::size_t>(k)] += plant_.extra_coulomb;  // for inverse_dynamics
            if (plant_.elastic()) {
                armature_[static_cast<std::size_t>(k)] = 0.0;  // the link's (set_brake)
                m_->jnt_stiffness[k] = plant_.joint_stiffness;
            }
        }
    }
    mj_forward(m_, d_);
}

SimArm::~SimArm() {
    if (d_) mj_deleteData(d_);
    if (m_) mj_deleteModel(m_);
}

double SimArm::time() const noexcept { return d_->time; }
double SimArm::timestep() const noexcept { return m_->opt.timestep; }
double SimArm::position(int k) const noexcept { return d_->qpos[k]; }
double SimArm::velocity(int k) const noexcept { return d_->qvel[k]; }

Eigen::VectorXd SimArm::positions() const { return Eigen::Map<const Eigen::VectorXd>(d_->qpos, n_); }
Eigen::VectorXd SimArm::velocities() const { return Eigen::Map<const Eigen::VectorXd>(d_->qvel, n_); }

void SimArm::check_size(const Eigen::VectorXd& v, const char* what) const {
    if (v.size() != n_)
        throw std::invalid_argument(std::string(what) + " has " + std::to_string(v.size()) + " values, the arm has " +
                                    std::to_string(n_) + " joints");
}

void SimArm::set_state(const Eigen::VectorXd& q, const Eigen::VectorXd& qd) {
    check_size(q, "q");
    check_size(qd, "q̇");
    for (int k = 0; k < n_; ++k) {
        d_->qpos[k] = q[k];
        d_->qvel[k] = braked_[static_cast<std::size_t>(k)] ? 0.0 : qd[k];
        held_[static_cast<std::size_t>(k)] = q[k];
        // The motor starts where the link is, the spring relaxed, the current loop at rest.
        motor_[static_cast<std::size_t>(k)] = {q[k], d_->qvel[k]};
        if (drive_ && plant_.elastic()) m_->qpos_spring[k] = q[k];
        lag_[static_cast<std::size_t>(k)].torque = 0.0;
        applied_[static_cast<std::size_t>(k)] = 0.0;
        mean_applied_[static_cast<std::size_t>(k)] = 0.0;
    }
    mj_forward(m_, d_);
}

double SimArm::sensor_position(int k) const noexcept {
    return drive_ && plant_.elastic() ? motor_[static_cast<std::size_t>(k)].angle : d_->qpos[k];
}

double SimArm::sensor_velocity(int k) const noexcept {
    return drive_ && plant_.elastic() ? motor_[static_cast<std::size_t>(k)].velocity : d_->qvel[k];
}

double SimArm::elastic_frequency_bound() {
    if (!(drive_ && plant_.elastic())) return 0.0;
    mj_forward(m_, d_);
    std::vector<double> M(static_cast<std::size_t>(n_) * static_cast<std::size_t>(n_));
    mj_fullM(m_, M.data(), d_->qM);
    double w = 0.0;
    for (int k = 0; k < n_; ++k) {
        const double link = M[static_cast<std::size_t>(k) * static_cast<std::size_t>(n_ + 1)];
        w = std::max(w, elastic_resonance(plant_.joint_stiffness, motor_inertia_[static_cast<std::size_t>(k)], link));
    }
    return w;
}

void SimArm::set_brake(int k, bool engaged) noexcept {
    auto& b = braked_[static_cast<std::size_t>(k)];
    if ((b != 0) == engaged) return;
    b = engaged ? 1 : 0;
    m_->dof_armature[k] = armature_[static_cast<std::size_t>(k)] + (engaged ? brake_armature_ : 0.0);
    if (engaged) {
        d_->qvel[k] = 0.0;
        held_[static_cast<std::size_t>(k)] = d_->qpos[k];
    }
}

void SimArm::step_period(const double* tau) noexcept {
    if (drive_) {
        step_with_effects(tau);
        return;
    }
    for (int k = 0; k < n_; ++k) {
        applied_[static_cast<std::size_t>(k)] = tau[k];
        mean_applied_[static_cast<std::size_t>(k)] = tau[k];
    }
    for (int k = 0; k < n_; ++k) d_->qfrc_applied[k] = tau[k] - offset_[static_cast<std::size_t>(k)];
    for (int s = 0; s < substeps_; ++s) {
        mj_step(m_, d_);
        // The huge armature kept the braked joint nearly still during the step (so the others
        // felt a locked joint); put it back exactly where the brake caught it.
        for (int k = 0; k < n_; ++k)
            if (braked_[static_cast<std::size_t>(k)]) {
                d_->qpos[k] = held_[static_cast<std::size_t>(k)];
                d_->qvel[k] = 0.0;
            }
    }
}

void SimArm::step_with_effects(const double* tau) noexcept {
    const double h = m_->opt.timestep;
    const bool elastic = plant_.elastic();
    for (int k = 0; k < n_; ++k) mean_applied_[static_cast<std::size_t>(k)] = 0.0;
    for (int s = 0; s < substeps_; ++s) {
        for (int k = 0; k < n_; ++k) {
            const auto ku = static_cast<std::size_t>(k);
            const double delivered = lag_[ku].advance(tau[k], h);
            const double angle = elastic ? motor_[ku].angle : d_->qpos[k];
            const double t = saturate(
                ripple_torque(delivered, angle, plant_.ripple, plant_.ripple_cycles, plant_.gear_ratio), limit_[ku]);
            substep_torque_[ku] = t;
            mean_applied_[ku] += t / substeps_;
            if (elastic) {
                link_q_[ku] = d_->qpos[k];
                damper_[ku] = damper_torque(motor_[ku], d_->qvel[k], plant_.joint_damping);
                m_->qpos_spring[k] = motor_midpoint(motor_[ku], h);
                d_->qfrc_applied[k] = damper_[ku] - offset_[ku];
            } else {
                d_->qfrc_applied[k] = t - offset_[ku];
            }
        }
        mj_step(m_, d_);
        for (int k = 0; k < n_; ++k) {
            const auto ku = static_cast<std::size_t>(k);
            if (braked_[ku]) {
                d_->qpos[k] = held_[ku];
                d_->qvel[k] = 0.0;
                motor_[ku].velocity = 0.0;  // the brake sits on the motor shaft: both sides held
            } else if (elastic) {
                step_motor(motor_[ku], substep_torque_[ku], 0.5 * (link_q_[ku] + d_->qpos[k]), damper_[ku],
                           plant_.joint_stiffness, motor_inertia_[ku], h);
            }
        }
    }
    // What the drive delivers now (the current loop's state, rippled and clipped at the end angle).
    for (int k = 0; k < n_; ++k) {
        const auto ku = static_cast<std::size_t>(k);
        const double angle = elastic ? motor_[ku].angle : d_->qpos[k];
        applied_[ku] = saturate(
            ripple_torque(lag_[ku].torque, angle, plant_.ripple, plant_.ripple_cycles, plant_.gear_ratio), limit_[ku]);
    }
}

Eigen::VectorXd SimArm::inverse_dynamics(const Eigen::VectorXd& q, const Eigen::VectorXd& qd,
                                         const Eigen::VectorXd& qdd) {
    check_size(q, "q");
    check_size(qd, "q̇");
    check_size(qdd, "q̈");
    mjData* d = mj_makeData(m_);
    // Coulomb friction as a constraint would make the result depend on the solver; zero it
    // for the call and add k_c sign(q̇) analytically (the controller's model of it).
    std::vector<double> saved(m_->dof_frictionloss, m_->dof_frictionloss + n_);
    for (int k = 0; k < n_; ++k) {
        d->qpos[k] = q[k];
        d->qvel[k] = qd[k];
        d->qacc[k] = qdd[k];
        m_->dof_frictionloss[k] = 0.0;
    }
    mj_inverse(m_, d);
    Eigen::VectorXd tau(n_);
    for (int k = 0; k < n_; ++k) {
        const auto ku = static_cast<std::size_t>(k);
        const double sign = qd[k] > 0.0 ? 1.0 : (qd[k] < 0.0 ? -1.0 : 0.0);
        tau[k] = d->qfrc_inverse[k] + coulomb_[ku] * sign + offset_[ku];
        m_->dof_frictionloss[k] = saved[ku];
    }
    mj_deleteData(d);
    return tau;
}

Eigen::VectorXd SimArm::forward_acceleration(const Eigen::VectorXd& q, const Eigen::VectorXd& qd,
                                             const Eigen::VectorXd& tau) {
    check_size(q, "q");
    check_size(qd, "q̇");
    check_size(tau, "τ");
    mjData* d = mj_makeData(m_);
    for (int k = 0; k < n_; ++k) {
        d->qpos[k] = q[k];
        d->qvel[k] = qd[k];
        d->qfrc_applied[k] = tau[k] - offset_[static_cast<std::size_t>(k)];
    }
    mj_forward(m_, d);
    Eigen::VectorXd qdd = Eigen::Map<const Eigen::VectorXd>(d->qacc, n_);
    mj_deleteData(d);
    return qdd;
}

SimArm::Energy SimArm::energy() {
    mj_forward(m_, d_);  // positions and mass matrix of the current state (mj_step leaves them one step old)
    // mj_energyPos/Vel compute nothing unless the energy flag is on; on only for this call so
    // the stepping path does not pay for it.
    const int flags = m_->opt.enableflags;
    m_->opt.enableflags |= mjENBL_ENERGY;
    mj_energyPos(m_, d_);
    mj_energyVel(m_, d_);
    m_->opt.enableflags = flags;
    return {d_->energy[0], d_->energy[1]};
}

}  // namespace vdc::drv
