#include "vdcbus/robot/rpy.hpp"

#include <cmath>

namespace vdc {

Mat3 rpy_to_matrix(const Vec3& rpy) {
    const double cr = std::cos(rpy.x()), sr = std::sin(rpy.x());
    const double cp = std::cos(rpy.y()), sp = std::sin(rpy.y());
    const double cy = std::cos(rpy.z()), sy = std::sin(rpy.z());
    // Rz(yaw)·Ry(pitch)·Rx(roll) multiplied out (URDF <origin rpy>).
    Mat3 R;
    R << cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr,
         sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr,
         -sp,     cp * sr,                cp * cr;
    return R;
}

Vec3 matrix_to_rpy(const Mat3& R) {
    const double cp = std::hypot(R(0, 0), R(1, 0));
    const double pitch = std::atan2(-R(2, 0), cp);
    if (cp < 1e-12) {
        // Gimbal lock: only roll ∓ yaw is defined; choose yaw = 0.
        return {std::atan2(-R(1, 2), R(1, 1)), pitch, 0.0};
    }
    return {std::atan2(R(2, 1), R(2, 2)), pitch, std::atan2(R(1, 0), R(0, 0))};
}

}  // namespace vdc
