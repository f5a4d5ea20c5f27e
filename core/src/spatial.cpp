#include "vdcbus/core/spatial.hpp"

#include <Eigen/Geometry>

namespace vdc {

Mat3 rotation_from_rpy(const Vec3& rpy) {
    const Mat3 rx = Eigen::AngleAxisd(rpy.x(), Vec3::UnitX()).toRotationMatrix();
    const Mat3 ry = Eigen::AngleAxisd(rpy.y(), Vec3::UnitY()).toRotationMatrix();
    const Mat3 rz = Eigen::AngleAxisd(rpy.z(), Vec3::UnitZ()).toRotationMatrix();
    return rz * ry * rx;
}

Pose pose_from_xyz_rpy(const Vec3& xyz, const Vec3& rpy) { return {rotation_from_rpy(rpy), xyz}; }

}  // namespace vdc
