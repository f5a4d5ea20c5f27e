#include "vdcbus/drivers/perturbation.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace vdc::drv {
namespace {

// splitmix64: a fixed, documented generator, so results do not depend on the standard
// library's distribution implementations.
class Uniform {
public:
    explicit Uniform(std::uint64_t seed) : state_(seed) {}
    // Uniform in [-1, 1].
    double symmetric() {
        std::uint64_t z = (state_ += 0x9E3779B97F4A7C15ull);
        z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
        z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
        z ^= z >> 31;
        const double unit = static_cast<double>(z >> 11) * 0x1.0p-53;  // [0, 1)
        return 2.0 * unit - 1.0;
    }

private:
    std::uint64_t state_;
};

RigidBody perturb_body(const RigidBody& b, double f, Uniform& u) {
    RigidBody out = b;
    out.mass = b.mass * (1.0 + f * u.symmetric());
    const double reach = b.com.norm();
    for (int i = 0; i < 3; ++i) out.com[i] = b.com[i] + f * reach * u.symmetric();

    Eigen::SelfAdjointEigenSolver<Mat3> eig(0.5 * (b.inertia + b.inertia.transpose()));
    Vec3 moments = eig.eigenvalues();
    Mat3 axes = eig.eigenvectors();
    for (int j = 0; j < 3; ++j) moments[j] *= 1.0 + f * u.symmetric();
    int largest = 0;
    moments.maxCoeff(&largest);
    const double others = moments.sum() - moments[largest];
    // Keeps I1 ≤ I2 + I3 with a margin of 1e-9: MuJoCo re-diagonalises the tensor and
    // rejects it if round-off puts it on the wrong side of the equality.
    moments[largest] = std::min(moments[largest], others * (1.0 - 1e-9));
    Vec3 axis(u.symmetric(), u.symmetric(), u.symmetric());
    const double angle = f * principal_axis_turn_per_fraction * u.symmetric();
    const Mat3 turn = axis.norm() > 1e-12 ? Mat3(Eigen::AngleAxisd(angle, axis.normalized())) : Mat3::Identity();
    axes = turn * axes;
    const Mat3 I = axes * moments.asDiagonal() * axes.transpose();
    out.inertia = 0.5 * (I + I.transpose());  // exactly symmetric
    return out;
}

}  // namespace

RobotDescription perturb_robot(const RobotDescription& nominal, double fraction, std::uint64_t seed) {
    if (!(fraction >= 0.0 && fraction < 1.0))
        throw std::invalid_argument("--perturb " + std::to_string(fraction) + " is outside [0, 1)");
    RobotDescription truth = nominal;
    Uniform u(seed);
    for (auto& m : truth.modules) {
        m.proximal_link = perturb_body(m.proximal_link, fraction, u);
        m.distal_link = perturb_body(m.distal_link, fraction, u);
        m.drive.rotor_inertia *= 1.0 + fraction * u.symmetric();
        m.drive.coulomb *= 1.0 + fraction * u.symmetric();
        m.drive.viscous *= 1.0 + fraction * u.symmetric();
        m.drive.offset *= 1.0 + fraction * u.symmetric();
    }
    return truth;
}

}  // namespace vdc::drv
