#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>

#include "sim_test_robots.hpp"
#include "vdcbus/drivers/perturbation.hpp"

namespace {

using vdc::drv::perturb_robot;

Eigen::Vector3d moments(const vdc::Mat3& I) { return Eigen::SelfAdjointEigenSolver<vdc::Mat3>(I).eigenvalues(); }

void expect_body_within(const vdc::RigidBody& nominal, const vdc::RigidBody& truth, double F) {
    // Tolerances: 1e-12 relative covers the round-off of (1+u)·x and the eigen decomposition.
    EXPECT_LE(std::abs(truth.mass - nominal.mass), F * nominal.mass * (1 + 1e-12));
    for (int i = 0; i < 3; ++i)
        EXPECT_LE(std::abs(truth.com[i] - nominal.com[i]), F * nominal.com.norm() * (1 + 1e-12) + 1e-15);
    const Eigen::Vector3d m0 = moments(nominal.inertia), m1 = moments(truth.inertia);
    for (int j = 0; j < 3; ++j) {
        // Sorted moments of a perturbed tensor lie within the sorted bounds of the originals.
        EXPECT_GE(m1[j], (1 - F) * m0[j] * (1 - 1e-9));
        EXPECT_LE(m1[j], (1 + F) * m0[j] * (1 + 1e-9));
        EXPECT_GT(m1[j], 0.0);
    }
    EXPECT_LE(m1[2], m1[0] + m1[1] + 1e-15) << "triangle inequality";
    EXPECT_EQ(truth.inertia, truth.inertia.transpose());
}

TEST(Perturbation, StaysWithinTheFraction) {
    const auto r = simtest::random_robot(6, 5);
    for (double F : {0.05, 0.3, 0.6}) {
        for (std::uint64_t seed : {1ull, 2ull, 99ull}) {
            const auto t = perturb_robot(r, F, seed);
            ASSERT_EQ(t.modules.size(), r.modules.size());
            for (std::size_t k = 0; k < r.modules.size(); ++k) {
                const auto& a = r.modules[k];
                const auto& b = t.modules[k];
                expect_body_within(a.proximal_link, b.proximal_link, F);
                expect_body_within(a.distal_link, b.distal_link, F);
                for (auto [x, y] : {std::pair{a.drive.rotor_inertia, b.drive.rotor_inertia},
                                    {a.drive.coulomb, b.drive.coulomb},
                                    {a.drive.viscous, b.drive.viscous},
                                    {a.drive.offset, b.drive.offset}})
                    EXPECT_LE(std::abs(y - x), F * std::abs(x) * (1 + 1e-12));
                EXPECT_EQ(b.joint_frame.p, a.joint_frame.p);
                EXPECT_EQ(b.tip_frame.R, a.tip_frame.R);
            }
        }
    }
}

TEST(Perturbation, ReproducibleFromTheSeedAndDifferentAcrossSeeds) {
    const auto r = simtest::random_robot(3, 8);
    const auto a = perturb_robot(r, 0.3, 42), b = perturb_robot(r, 0.3, 42), c = perturb_robot(r, 0.3, 43);
    double diff_ac = 0.0;
    for (std::size_t k = 0; k < r.modules.size(); ++k) {
        EXPECT_EQ(a.modules[k].distal_link.mass, b.modules[k].distal_link.mass);
        EXPECT_EQ(a.modules[k].distal_link.inertia, b.modules[k].distal_link.inertia);
        EXPECT_EQ(a.modules[k].proximal_link.com, b.modules[k].proximal_link.com);
        EXPECT_EQ(a.modules[k].drive.viscous, b.modules[k].drive.viscous);
        diff_ac += std::abs(a.modules[k].distal_link.mass - c.modules[k].distal_link.mass);
    }
    EXPECT_GT(diff_ac, 1e-6);
    // It really perturbs: at F = 0.3 the masses move by a visible fraction on average.
    double rel = 0.0;
    for (std::size_t k = 0; k < r.modules.size(); ++k)
        rel += std::abs(a.modules[k].distal_link.mass / r.modules[k].distal_link.mass - 1.0);
    EXPECT_GT(rel / static_cast<double>(r.modules.size()), 0.01);
}

TEST(Perturbation, ZeroFractionIsTheFile) {
    const auto r = simtest::random_robot(2, 9);
    const auto t = perturb_robot(r, 0.0, 5);
    for (std::size_t k = 0; k < r.modules.size(); ++k) {
        EXPECT_EQ(t.modules[k].distal_link.mass, r.modules[k].distal_link.mass);
        EXPECT_LT((t.modules[k].distal_link.inertia - r.modules[k].distal_link.inertia).norm(), 1e-15);
    }
}

TEST(Perturbation, RejectsFractionsOutsideTheRange) {
    const auto r = simtest::random_robot(1, 1);
    EXPECT_THROW(perturb_robot(r, -0.1, 1), std::invalid_argument);
    EXPECT_THROW(perturb_robot(r, 1.0, 1), std::invalid_argument);
}

}  // namespace
