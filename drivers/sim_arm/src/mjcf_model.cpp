#include "vdcbus/drivers/mjcf_model.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <cstdio>
#include <stdexcept>
#include <string>

namespace vdc::drv {
namespace {

std::string num(double v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.17g", v);
    return buf;
}

std::string vec(const Vec3& v) { return num(v[0]) + " " + num(v[1]) + " " + num(v[2]); }

std::string quat(const Mat3& R) {
    const Eigen::Quaterniond q(R);
    return num(q.w()) + " " + num(q.x()) + " " + num(q.y()) + " " + num(q.z());
}

std::string placement(const Pose& p) { return "pos=\"" + vec(p.p) + "\" quat=\"" + quat(p.R) + "\""; }

// The principal axes are computed here (Eigen, ~1e-16 relative) and written as quat +
// diaginertia: MuJoCo 2.2's own diagonalisation of `fullinertia` (mju_eig3) is only good to
// ~1e-7 relative, which would show up as a 1e-7 torque error against KDL.
std::string inertial(const RigidBody& b) {
    Eigen::SelfAdjointEigenSolver<Mat3> eig(0.5 * (b.inertia + b.inertia.transpose()));
    Mat3 axes = eig.eigenvectors();
    if (axes.determinant() < 0.0) axes.col(2) = -axes.col(2);  // a rotation, not a reflection
    const Vec3 d = eig.eigenvalues();
    return "<inertial pos=\"" + vec(b.com) + "\" quat=\"" + quat(axes) + "\" mass=\"" + num(b.mass) +
           "\" diaginertia=\"" + vec(d) + "\"/>";
}

}  // namespace

const char* integrator_name(Integrator i) {
    switch (i) {
        case Integrator::rk4: return "RK4";
        case Integrator::euler: return "Euler";
        case Integrator::implicit: return "implicit";
    }
    return "RK4";
}

std::string robot_to_mjcf(const RobotDescription& robot, const MjcfOptions& options) {
    if (robot.modules.empty()) throw std::invalid_argument("robot '" + robot.name + "' has no module");
    if (!(options.timestep_s > 0.0)) throw std::invalid_argument("MuJoCo timestep must be > 0 s");

    std::string x;
    x += "<mujoco model=\"vdcbus\">\n";
    x += "  <compiler angle=\"radian\" inertiafromgeom=\"false\"/>\n";
    x += "  <option timestep=\"" + num(options.timestep_s) + "\" gravity=\"" + vec(robot.gravity) +
         "\" integrator=\"" + integrator_name(options.integrator) + "\"/>\n";
    x += "  <worldbody>\n";
    std::string indent = "    ";
    std::string closing;
    for (std::size_t k = 0; k < robot.modules.size(); ++k) {
        const ModuleDescriptor& m = robot.modules[k];
        const std::string id = "m" + std::to_string(k + 1);
        const Pose mount{m.mount_R, Vec3::Zero()};
        const Pose B_in_parent = k == 0 ? robot.base_mount * mount : mount;
        x += indent + "<body name=\"" + id + "_proximal\" " + placement(B_in_parent) + ">\n";
        x += indent + "  " + inertial(m.proximal_link) + "\n";
        // T_k in B_k at q = 0; the hinge in T_k coordinates: A_k's origin and z axis.
        const Pose T_in_B = m.joint_frame * m.tip_frame;
        const Pose A_in_T = m.tip_frame.inverse();
        x += indent + "  <body name=\"" + id + "_distal\" " + placement(T_in_B) + ">\n";
        x += indent + "    <joint name=\"j" + std::to_string(k + 1) + "\" type=\"hinge\" pos=\"" + vec(A_in_T.p) +
             "\" axis=\"" + vec(A_in_T.R.col(2)) + "\" limited=\"false\" armature=\"" + num(m.drive.rotor_inertia) +
             "\" damping=\"" + num(m.drive.viscous) + "\" frictionloss=\"" + num(m.drive.coulomb) + "\"/>\n";
        x += indent + "    " + inertial(m.distal_link) + "\n";
        closing = indent + "  </body>\n" + indent + "</body>\n" + closing;
        indent += "    ";
    }
    x += closing;
    x += "  </worldbody>\n</mujoco>\n";
    return x;
}

}  // namespace vdc::drv
