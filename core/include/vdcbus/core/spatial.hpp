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

// Ω(a) = blockdiag([a×], [a×]) (VDC-MATH Step 2).
inline Mat6 omega_operator(const Vec3& a) {
    Mat6 o = Mat6::Zero();
    o.topLeftCorner<3, 3>() = skew(a);
    o.bottomRightCorner<3, 3>() = skew(a);
    return o;
}

// z = [0,0,0,0,0,1]ᵀ: the joint's rotation about A_k's z axis.
inline Vec6 joint_axis() {
    Vec6 z = Vec6::Zero();
    z(5) = 1.0;
    return z;
}

// Pose of A_k in B_k at joint angle q: the fixed joint_frame offset, then Rz(q).
inline Pose joint_pose(const Pose& joint_frame, double q) {
    return {joint_frame.R * rot_z(q), joint_frame.p};
}

}  // namespace vdc
