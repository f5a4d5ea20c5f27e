// The two baselines the distributed law is compared with (docs/master.md "Baselines").
// Both run in the master and send τ in Communication D's value to modules started with
// `--controller torque`. Pure: time enters as dt; compute() allocates nothing.
#pragma once
#include <array>
#include <memory>
#include <span>
#include <vector>

#include <kdl/chain.hpp>
#include <kdl/chainidsolver_recursive_newton_euler.hpp>
#include <kdl/jntarray.hpp>

#include "vdcbus/core/master_law.hpp"
#include "vdcbus/core/module_descriptor.hpp"
#include "vdcbus/master/limits.hpp"

namespace vdc::master {

struct PidGains {
    double kp = 300.0;  // N·m/rad
    double ki = 100.0;  // N·m/(rad·s)
    double kd = 15.0;   // N·m·s/rad
};

// Independent joint PID: τ_k = Kp e + Ki ∫e dt + Kd ė, e = q_d − q, ė = q̇_d − q̇ (what a
// simple module does). The integral is clamped so Ki ∫e stays within ±limits.torque.
class PidLaw {
public:
    PidLaw(const PidGains& g, std::span<const ModuleDescriptor> modules);
    void compute(std::span<const double> q, std::span<const double> qd, std::span<const JointSetpoint> desired,
                 double dt, std::span<double> tau) noexcept;
    // The integrators back to zero (a resume: nothing of before the hold is carried over).
    void reset() noexcept { integral_.fill(0.0); }

private:
    PidGains g_;
    std::size_t n_;
    std::array<double, kMaxModules> integral_{};
    std::array<double, kMaxModules> torque_limit_{};
};

struct CtcGains {
    double kp = 400.0;  // 1/s²: ω_n = 20 rad/s
    double kd = 40.0;   // 1/s: ζ = 1
};

// Centralised computed torque from the nominal model of the descriptors:
//   τ = M(q) a + C(q, q̇) q̇ + G(q) + I_m a + k_c sign(q̇) + k_v q̇ + c,   a = q̈_d + Kd ė + Kp e,
// with M a + C q̇ + G from KDL's recursive Newton-Euler (one call, no matrices formed).
class CtcLaw {
public:
    CtcLaw(const CtcGains& g, std::span<const ModuleDescriptor> modules, const Pose& base_mount, const Vec3& gravity);
    void compute(std::span<const double> q, std::span<const double> qd, std::span<const JointSetpoint> desired,
                 std::span<double> tau) noexcept;

private:
    CtcGains g_;
    std::vector<Drive> drive_;
    std::vector<double> torque_limit_;  // limits.torque per joint: the output is clamped to it
    KDL::Chain chain_;
    std::unique_ptr<KDL::ChainIdSolver_RNE> solver_;
    KDL::JntArray q_, qd_, qdd_, tau_;
    KDL::Wrenches f_ext_;
};

// KDL chain of the descriptors: per module a fixed segment to B_k carrying the proximal link,
// a fixed massless segment to A_k, and a RotZ segment whose tip is T_k carrying the distal
// link (the construction of tests/core/kdl_reference.hpp).
KDL::Chain kdl_chain_of(std::span<const ModuleDescriptor> modules, const Pose& base_mount);

}  // namespace vdc::master
