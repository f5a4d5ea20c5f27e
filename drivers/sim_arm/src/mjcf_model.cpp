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

// b (given in frame C) in the coordinates of a frame P, C = P · {R, p}: the same body.
RigidBody transformed(const RigidBody& b, const Pose& C_in_P) {
    RigidBody out;
    out.mass = b.mass;
    out.com = C_in_P.p + C_in_P.R * b.com;
    out.inertia = C_in_P.R * b.inertia * C_in_P.R.transpose();
    return out;
}

}  // namespace

RigidBody rigid_union(const RigidBody& a, const RigidBody& b) {
    RigidBody u;
    u.mass = a.mass + b.mass;
    if (!(u.mass > 0.0)) {  // two massless links: nothing to weigh the centres by
        u.com = a.com;
        u.inertia = a.inertia + b.inertia;
        return u;
    }
    u.com = (a.mass * a.com + b.mass * b.com) / u.mass;
    // Parallel-axis theorem, each tensor moved from its own com to the common one.
    const auto shifted = [&u](const RigidBody& l) -> Mat3 {
        const Vec3 d = l.com - u.com;
        return l.inertia + l.mass * (d.squaredNorm() * Mat3::Identity() - d * d.transpose());
    };
    u.inertia = shifted(a) + shifted(b);
    u.inertia = 0.5 * (u.inertia + u.inertia.transpose());
    return u;
}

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
    // Module 1's proximal link is welded to the world: a static body. Then one body per
    // module, m<k> = frame T_k with hinge j<k>, carrying the distal link of module k and the
    // proximal link of module k+1 (welded to it at mount_R) as one rigid body: n + 1 bodies,
    // nested n deep (two bodies per module nested 2n deep, beyond tinyxml2's element-depth
    // limit of 100 for 64 modules).
    const ModuleDescriptor& first = robot.modules.front();
    x += "    <body name=\"m1_proximal\" " + placement(robot.base_mount * Pose{first.mount_R, Vec3::Zero()}) + ">\n";
    x += "      " + inertial(first.proximal_link) + "\n";
    std::string indent = "      ";
    std::string closing = "    </body>\n";
    for (std::size_t k = 0; k < robot.modules.size(); ++k) {
        const ModuleDescriptor& m = robot.modules[k];
        const std::string id = std::to_string(k + 1);
        // T_k at q = 0 in its parent: in B_k (module 1: the static body) or, for k > 1, in
        // T_{k-1} through B_k = T_{k-1} · mount_R.
        const Pose T_in_B = m.joint_frame * m.tip_frame;
        const Pose T_in_parent = k == 0 ? T_in_B : Pose{m.mount_R, Vec3::Zero()} * T_in_B;
        // The hinge in T_k coordinates: A_k's origin and z axis.
        const Pose A_in_T = m.tip_frame.inverse();
        RigidBody link = m.distal_link;  // in T_k
        if (k + 1 < robot.modules.size()) {
            const ModuleDescriptor& next = robot.modules[k + 1];
            link = rigid_union(link, transformed(next.proximal_link, Pose{next.mount_R, Vec3::Zero()}));
        }
        x += indent + "<body name=\"m" + id + "\" " + placement(T_in_parent) + ">\n";
        x += indent + "  <joint name=\"j" + id + "\" type=\"hinge\" pos=\"" + vec(A_in_T.p) + "\" axis=\"" +
             vec(A_in_T.R.col(2)) + "\" limited=\"false\" armature=\"" + num(m.drive.rotor_inertia) +
             "\" damping=\"" + num(m.drive.viscous) + "\" frictionloss=\"" + num(m.drive.coulomb) + "\"/>\n";
        x += indent + "  " + inertial(link) + "\n";
        closing = indent + "</body>\n" + closing;
        indent += "  ";
    }
    x += closing;
    x += "  </worldbody>\n</mujoco>\n";
    return x;
}

}  // namespace vdc::drv
