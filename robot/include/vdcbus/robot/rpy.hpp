// Roll-pitch-yaw angles as URDF uses them: R = Rz(yaw) · Ry(pitch) · Rx(roll).
#pragma once
#include "vdcbus/core/types.hpp"

namespace vdc {

// rpy = (roll, pitch, yaw), radians.
Mat3 rpy_to_matrix(const Vec3& rpy);

// One rpy triple with rpy_to_matrix(result) ≈ R (pitch in [-π/2, π/2]; at gimbal lock yaw = 0).
Vec3 matrix_to_rpy(const Mat3& R);

}  // namespace vdc
