// Fixed-size Eigen types used everywhere in vdcbus. Fixed size = no heap on the per-cycle path.
#pragma once
#include <Eigen/Core>
#include <Eigen/Geometry>  // cross products

namespace vdc {

using Vec3 = Eigen::Matrix<double, 3, 1>;
using Mat3 = Eigen::Matrix<double, 3, 3>;
// Generalized velocity V = [v; ω] and force F = [f; m]: linear part first (seed Section II-A).
using Vec6 = Eigen::Matrix<double, 6, 1>;
using Mat6 = Eigen::Matrix<double, 6, 6>;
// The 13 rigid-body parameters θ_A of seed eq. 4 (order in docs/vdc-math.md).
using Theta13 = Eigen::Matrix<double, 13, 1>;
using Regressor13 = Eigen::Matrix<double, 6, 13>;
// The 4 joint parameters θ_k = [I_m, k_c, k_v, c] of seed eq. 21.
using Theta4 = Eigen::Matrix<double, 4, 1>;

// Pose of a child frame in a parent frame: R = ᴾR_C, p = vector from P's origin to C's origin, in P.
struct Pose {
    Mat3 R = Mat3::Identity();
    Vec3 p = Vec3::Zero();

    Pose operator*(const Pose& child) const { return {R * child.R, p + R * child.p}; }
    Pose inverse() const { return {R.transpose(), -(R.transpose() * p)}; }
};

}  // namespace vdc
