// Spatial algebra of seed Section II-A: U transforms between body frames.
#pragma once
#include <cmath>

#include "vdcbus/core/types.hpp"

namespace vdc {

// [a×]: the skew matrix with [a×] b = a × b.
inline Mat3 skew(const Vec3& a) {
    Mat3 s;
    s << 0.0, -a.z(), a.y(),
         a.z(), 0.0, -a.x(),
         -a.y(), a.x(), 0.0;
    return s;
}

inline Mat3 rot_z(double angle) {
    const double c = std::cos(angle), s = std::sin(angle);
    Mat3 r;
    r << c, -s, 0.0,
         s, c, 0.0,
         0.0, 0.0, 1.0;
    return r;
}

// URDF convention: R = Rz(yaw) · Ry(pitch) · Rx(roll).
Mat3 rotation_from_rpy(const Vec3& rpy);
Pose pose_from_xyz_rpy(const Vec3& xyz, const Vec3& rpy);

// ᴬU_B for the pose of B in A (seed eq. 1): ᴬF = ᴬU_B ᴮF, and ᴮV = ᴬU_Bᵀ ᴬV (seed eq. 2).
inline Mat6 force_transform(const Pose& pose_of_b_in_a) {
    Mat6 u;
    u.topLeftCorner<3, 3>() = pose_of_b_in_a.R;
    u.topRightCorner<3, 3>().setZero();
    u.bottomLeftCorner<3, 3>() = skew(pose_of_b_in_a.p) * pose_of_b_in_a.R;
    u.bottomRightCorner<3, 3>() = pose_of_b_in_a.R;
    return u;
}

// The same two maps in block form, for the per-cycle code: ᴮV = ᴬU_Bᵀ ᴬV = [Rᵀ(v + ω × p); Rᵀ ω]
// and ᴬF = ᴬU_B ᴮF = [R f; p × (R f) + R m]. Equal to the 6×6 products up to round-off, at a
// fraction of the cost: no 6×6 matrix is built or multiplied. Written out per coefficient:
// Eigen's small cross and transposed products mix scalar stores with vector loads of the same
// temporaries here, which stalls on store forwarding.
inline Vec6 velocity_to_child(const Pose& pose_of_b_in_a, const Vec6& v_a) {
    const Mat3& r = pose_of_b_in_a.R;
    const Vec3& p = pose_of_b_in_a.p;
    const double ux = v_a(0) + (v_a(4) * p(2) - v_a(5) * p(1));  // v + ω × p
    const double uy = v_a(1) + (v_a(5) * p(0) - v_a(3) * p(2));
    const double uz = v_a(2) + (v_a(3) * p(1) - v_a(4) * p(0));
    Vec6 v_b;
    for (int i = 0; i < 3; ++i) {  // Rᵀ u, Rᵀ ω
        v_b(i) = r(0, i) * ux + r(1, i) * uy + r(2, i) * uz;
        v_b(i + 3) = r(0, i) * v_a(3) + r(1, i) * v_a(4) + r(2, i) * v_a(5);
    }
    return v_b;
}
inline Vec6 force_to_parent(const Pose& pose_of_b_in_a, const Vec6& f_b) {
    const Mat3& r = pose_of_b_in_a.R;
    const Vec3& p = pose_of_b_in_a.p;
    const double fx = r(0, 0) * f_b(0) + r(0, 1) * f_b(1) + r(0, 2) * f_b(2);  // R f
    const double fy = r(1, 0) * f_b(0) + r(1, 1) * f_b(1) + r(1, 2) * f_b(2);
    const double fz = r(2, 0) * f_b(0) + r(2, 1) * f_b(1) + r(2, 2) * f_b(2);
    Vec6 f_a;
    f_a(0) = fx;
    f_a(1) = fy;
    f_a(2) = fz;
    f_a(3) = (p(1) * fz - p(2) * fy) + (r(0, 0) * f_b(3) + r(0, 1) * f_b(4) + r(0, 2) * f_b(5));  // p × (R f) + R m
    f_a(4) = (p(2) * fx - p(0) * fz) + (r(1, 0) * f_b(3) + r(1, 1) * f_b(4) + r(1, 2) * f_b(5));
    f_a(5) = (p(0) * fy - p(1) * fx) + (r(2, 0) * f_b(3) + r(2, 1) * f_b(4) + r(2, 2) * f_b(5));
    return f_a;
}

// Ω(a) = blockdiag([a×], [a×]) (docs/vdc-math.md, Step 2).
inline Mat6 omega_operator(const Vec3& a) {
    Mat6 o = Mat6::Zero();
    o.topLeftCorner<3, 3>() = skew(a);
    o.bottomRightCorner<3, 3>() = skew(a);
    return o;
}

// Ω(z q̇) x = q̇ [ẑ × x_v; ẑ × x_ω] for the joint axis, without building Ω.
inline Vec6 joint_omega_times(double qd, const Vec6& x) {
    Vec6 y;
    y << -qd * x(1), qd * x(0), 0.0, -qd * x(4), qd * x(3), 0.0;
    return y;
}

// z = [0,0,0,0,0,1]ᵀ: the joint's rotation about A_k's z axis.
inline Vec6 joint_axis() {
    Vec6 z = Vec6::Zero();
    z(5) = 1.0;
    return z;
}

// Pose of A_k in B_k at joint angle q: the fixed joint_frame offset, then Rz(q).
// R·Rz(q) column by column (the product's third column is R's own): the same values as the
// full 3×3 product, without its multiplications by 0 and 1.
inline Pose joint_pose(const Pose& joint_frame, double q) {
    const double c = std::cos(q), s = std::sin(q);
    const Mat3& r = joint_frame.R;
    Pose a;
    a.R.col(0) = r.col(0) * c + r.col(1) * s;
    a.R.col(1) = r.col(0) * -s + r.col(1) * c;
    a.R.col(2) = r.col(2);
    a.p = joint_frame.p;
    return a;
}

}  // namespace vdc
