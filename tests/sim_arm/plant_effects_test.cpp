// The plant's non-ideal effects (plant_effects.hpp, docs/sim-arm.md "The plant"): each checked
// against the value its option documents. Everything runs in lock-step or offline, so the
// results are deterministic.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <numbers>
#include <numeric>
#include <vector>

#include <mujoco/mujoco.h>

#include "sim_test_robots.hpp"
#include "vdcbus/drivers/drive_torque.hpp"
#include "vdcbus/drivers/gaussian_stream.hpp"
#include "vdcbus/drivers/plant_effects.hpp"
#include "vdcbus/drivers/plant_sensors.hpp"
#include "vdcbus/drivers/shared_segment.hpp"
#include "vdcbus/drivers/sim_arm.hpp"
#include "vdcbus/drivers/sim_server.hpp"

namespace {

using vdc::drv::PlantEffects;
using vdc::drv::PlantSensors;
using vdc::drv::SimArm;
using vdc::drv::SimArmOptions;
namespace sim = vdc::drv::sim;
constexpr double kPi = std::numbers::pi;

// One joint about the world's z, no gravity, no friction: the link's inertia about the axis is
// exactly `link_inertia` (com on the axis), so every response has a closed form.
vdc::RobotDescription one_joint(double link_inertia, double rotor_inertia, double torque_limit = 100.0) {
    vdc::RobotDescription r;
    r.name = "one_joint";
    r.gravity = vdc::Vec3::Zero();
    vdc::ModuleDescriptor m;
    m.name = "m1";
    m.proximal_link.mass = 1.0;
    m.proximal_link.inertia = 0.01 * vdc::Mat3::Identity();
    m.distal_link.mass = 1.0;
    m.distal_link.com = vdc::Vec3::Zero();
    m.distal_link.inertia = link_inertia * vdc::Mat3::Identity();
    m.drive.rotor_inertia = rotor_inertia;
    m.limits = {-100.0, 100.0, 100.0, torque_limit};
    r.modules.push_back(m);
    return r;
}

SimArmOptions arm_options(const PlantEffects& plant, int substeps = 1) {
    SimArmOptions o;
    o.control_period_s = 1e-3;
    o.substeps = substeps;
    o.plant = plant;
    return o;
}

void start_at(SimArm& arm, double q, double qd = 0.0) {
    Eigen::VectorXd q0(1), qd0(1);
    q0 << q;
    qd0 << qd;
    arm.set_state(q0, qd0);
}

TEST(PlantEffects, IdealHasNoEffectAndRealisticHasTheDocumentedValues) {
    const PlantEffects ideal = vdc::drv::ideal_plant();
    EXPECT_FALSE(ideal.drive_effects());
    EXPECT_FALSE(ideal.sensor_effects());
    const PlantEffects r = vdc::drv::realistic_plant();
    EXPECT_TRUE(r.drive_effects());
    EXPECT_TRUE(r.sensor_effects());
    EXPECT_EQ(r.encoder_lines, 2000);
    EXPECT_EQ(r.encoder_edges, 4);
    EXPECT_EQ(r.gear_ratio, 100.0);
    // 2π / (2000 · 4 · 100): 800 000 counts per joint revolution.
    EXPECT_DOUBLE_EQ(r.encoder_step(), 2.0 * kPi / 800000.0);
    EXPECT_EQ(vdc::drv::check_plant(r), "");
}

TEST(PlantEffects, BadValuesNameTheSettingAndItsRange) {
    PlantEffects p;
    p.encoder_edges = 3;
    EXPECT_NE(vdc::drv::check_plant(p).find("--encoder-edges 3"), std::string::npos);
    p = {};
    p.ripple = 0.7;
    EXPECT_NE(vdc::drv::check_plant(p).find("--ripple 0.7 is outside [0, 0.5]"), std::string::npos);
    p = {};
    p.current_lag_s = -1e-3;
    EXPECT_NE(vdc::drv::check_plant(p).find("--current-lag"), std::string::npos);
    EXPECT_THROW(SimArm(one_joint(0.03, 0.07), arm_options(p)), std::invalid_argument);
}

// An ideal plant given explicitly steps exactly as the default one (the code path of the
// ideal arm is the one from before the effects existed).
TEST(PlantEffects, IdealPlantIsBitIdenticalToTheDefaultArm) {
    const auto robot = simtest::random_robot(3, 11);
    SimArmOptions plain;
    plain.control_period_s = 1e-3;
    SimArm a(robot, plain), b(robot, arm_options(vdc::drv::ideal_plant()));
    const double tau[3] = {0.3, -0.2, 0.1};
    for (int c = 0; c < 200; ++c) {
        a.step_period(tau);
        b.step_period(tau);
    }
    for (int k = 0; k < 3; ++k) {
        EXPECT_EQ(a.position(k), b.position(k));
        EXPECT_EQ(a.velocity(k), b.velocity(k));
    }
}

// --- 1. Encoder -----------------------------------------------------------------------------

TEST(PlantEncoder, PositionsAreWholeCountsAndVelocityIsTheirDifference) {
    PlantEffects p;
    p.encoder_lines = 2000;
    p.encoder_edges = 4;
    p.gear_ratio = 100.0;
    const double step = p.encoder_step(), T = 1e-3;
    PlantSensors s(p, 1, T);
    double previous = 0.0;
    for (int c = 0; c < 2000; ++c) {
        const double t = c * T;
        const double q = 0.7 * std::sin(3.0 * t) + 0.01 * t;  // true position
        const double qd = 2.1 * std::cos(3.0 * t) + 0.01;
        if (c == 0)
            s.start(0, q, qd, 0.0);
        else
            s.sample(0, q, qd, 0.0);
        const double reported = s.position(0);
        // A whole number of counts: |q|/step ≤ 0.72 / 7.85e-6 ≈ 9.2e4, so the quotient's
        // rounding is ~1e-11 counts; 1e-6 counts is far below one count and far above it.
        const double counts = reported / step;
        EXPECT_NEAR(counts, std::nearbyint(counts), 1e-6) << "cycle " << c;
        EXPECT_LE(std::abs(reported - q), 0.5 * step * (1.0 + 1e-9));  // rounding to the nearest count
        // The velocity is the backward difference of the reported positions, nothing else.
        const double expected = c == 0 ? 0.0 : (reported - previous) / T;
        EXPECT_EQ(s.velocity(0), expected) << "cycle " << c;
        previous = reported;
    }
}

// The same through the simulator's publish path: the arm moves, the segment shows counts.
TEST(PlantEncoder, PublishedStateIsQuantisedAndDifferenced) {
    PlantEffects p;
    p.encoder_lines = 2000;
    SimArm arm(one_joint(0.03, 0.07), arm_options(p));
    start_at(arm, 0.1, 0.5);
    const std::string shm = "vdc-test-plant-" + std::to_string(::getpid());
    auto seg = sim::SharedSegment::create(shm, 1, 1e-3, sim::ClockMode::lockstep);
    vdc::drv::SimServerOptions so;
    so.period_s = 1e-3;
    vdc::drv::SimServer server(arm, seg, one_joint(0.03, 0.07), so);
    const double step = p.encoder_step();
    const double tau[1] = {0.2};
    double previous = 0.0;
    for (std::uint64_t c = 0; c < 300; ++c) {
        if (c > 0) arm.step_period(tau);
        server.publish(c, arm.applied_torques());
        sim::StateSample st;
        ASSERT_TRUE(sim::read_state(seg.segment().slots[0], st));
        EXPECT_NEAR(st.position / step, std::nearbyint(st.position / step), 1e-6);
        EXPECT_LE(std::abs(st.position - arm.position(0)), 0.5 * step * (1.0 + 1e-9));
        EXPECT_EQ(st.velocity, c == 0 ? 0.0 : (st.position - previous) / 1e-3);
        previous = st.position;
    }
    // It moved (0.5 rad/s for 0.3 s): the test saw many different counts, not one.
    EXPECT_GT(std::abs(arm.position(0) - 0.1) / step, 1000.0);
}

// --- 2. Noise -------------------------------------------------------------------------------

// Mean and σ of (reported − true) over N samples. Tolerances: 5 standard errors, σ/√N for the
// mean and σ/√(2N) for the sample σ (Gaussian, large N): a correct generator fails one of the
// four checks with probability ~2e-6; and the draws are fixed by the seed, so the test is
// deterministic anyway.
TEST(PlantNoise, MeanAndSigmaMatchTheSettings) {
    PlantEffects p;
    p.position_noise = 1e-3;
    p.torque_noise = 0.05;
    p.seed = 4;
    const int N = 20000;
    PlantSensors s(p, 2, 1e-3);
    std::vector<double> eq, et;
    for (int c = 0; c < N; ++c) {
        const double q = 0.3 * std::sin(0.001 * c), tau = 2.0 * std::cos(0.002 * c);
        for (int k = 0; k < 2; ++k) {
            if (c == 0)
                s.start(k, q, 0.0, tau);
            else
                s.sample(k, q, 0.0, tau);
        }
        eq.push_back(s.position(1) - q);
        et.push_back(s.torque(1) - tau);
    }
    const auto check = [N](const std::vector<double>& e, double sigma, const char* what) {
        const double mean = std::accumulate(e.begin(), e.end(), 0.0) / N;
        double ss = 0.0;
        for (double v : e) ss += (v - mean) * (v - mean);
        const double sd = std::sqrt(ss / (N - 1));
        EXPECT_NEAR(mean, 0.0, 5.0 * sigma / std::sqrt(N)) << what;
        EXPECT_NEAR(sd, sigma, 5.0 * sigma / std::sqrt(2.0 * N)) << what;
    };
    check(eq, 1e-3, "position");
    check(et, 0.05, "torque");
}

TEST(PlantNoise, SameSeedSameDrawsOtherSeedOtherDrawsAndStreamsAreIndependent) {
    const auto draws = [](std::uint64_t seed, bool with_position) {
        PlantEffects p;
        p.torque_noise = 0.05;
        p.position_noise = with_position ? 1e-4 : 0.0;
        p.seed = seed;
        PlantSensors s(p, 3, 1e-3);
        std::vector<double> out;
        for (int c = 0; c < 100; ++c)
            for (int k = 0; k < 3; ++k) {
                c == 0 ? s.start(k, 0.0, 0.0, 1.0) : s.sample(k, 0.0, 0.0, 1.0);
                out.push_back(s.torque(k));
            }
        return out;
    };
    EXPECT_EQ(draws(7, true), draws(7, true));
    const auto a = draws(7, true), b = draws(8, true);
    int same = 0;
    for (std::size_t i = 0; i < a.size(); ++i) same += a[i] == b[i];
    EXPECT_EQ(same, 0);
    // The torque stream does not move when the position noise is switched on.
    EXPECT_EQ(draws(7, false), draws(7, true));
    // Joints draw from different streams.
    EXPECT_NE(a[0], a[1]);
}

// --- 6. Current-loop lag --------------------------------------------------------------------

// Time constant = one period: after a unit step the delivered torque is 1 − 1/e (the exact
// solution, so to round-off), and the joint got the impulse ∫(1 − e^{−t/T}) dt = T/e: its
// velocity is T/(e J) exactly up to RK4's round-off on a constant-inertia joint (1e-9 relative).
TEST(PlantDrive, CurrentLagReachesOneMinusOneOverEAfterOneTimeConstant) {
    PlantEffects p;
    p.current_lag_s = 1e-3;
    const double J = 0.03 + 0.07;  // link about its axis + rotor
    SimArm arm(one_joint(0.03, 0.07), arm_options(p, 4));
    start_at(arm, 0.0);
    const double tau[1] = {1.0};
    arm.step_period(tau);
    EXPECT_NEAR(arm.applied_torques()[0], 1.0 - std::exp(-1.0), 1e-12);
    EXPECT_NEAR(arm.mean_applied_torque(0), std::exp(-1.0), 1e-12);
    EXPECT_NEAR(arm.velocity(0), 1e-3 * std::exp(-1.0) / J, 1e-9 * 1e-3 / J);
    // Five time constants on it is within e^-6 of the command.
    for (int c = 0; c < 5; ++c) arm.step_period(tau);
    EXPECT_NEAR(arm.applied_torques()[0], 1.0, std::exp(-6.0) * 1.0001);
}

// --- 7. Saturation and 4. ripple --------------------------------------------------------------

// Ripple a sin(cycles · gear · q) at the realistic 24 cycles per motor revolution, 1:100. At
// the peak the drive delivers τ (1 + a), at a trough τ (1 − a), at a zero crossing τ. In the
// period the joint turns by at most ½ (1.1 / 0.1) (1 ms)² = 5.5e-6 rad, which moves the ripple's
// phase by 2400 · 5.5e-6 = 0.013 rad: sin stays within 1 − cos(0.013) = 9e-5 of its peak and
// within 0.013 of zero, so the tolerance is 2e-4 τ at the peaks and 0.014 a τ at the crossing.
TEST(PlantDrive, RippleScalesTheTorqueByItsDocumentedAmplitude) {
    PlantEffects p;
    p.ripple = 0.1;
    p.ripple_cycles = 24;
    p.gear_ratio = 100.0;
    const double per_rad = 24.0 * 100.0;
    const double tau[1] = {1.0};
    const auto mean_at = [&](double phase) {
        SimArm arm(one_joint(0.03, 0.07), arm_options(p, 4));
        start_at(arm, phase / per_rad);
        arm.step_period(tau);
        return arm.mean_applied_torque(0);
    };
    EXPECT_NEAR(mean_at(kPi / 2.0), 1.1, 2e-4);
    EXPECT_NEAR(mean_at(-kPi / 2.0), 0.9, 2e-4);
    EXPECT_NEAR(mean_at(0.0), 1.0, 0.014 * 0.1);
}

// limits.torque 5 N·m: a ripple peak that would deliver 4.8 · 1.1 = 5.28 delivers 5, and a
// command of 8 (which the server clips too) never gets past 5 through lag and ripple.
TEST(PlantDrive, DriveOutputSaturatesAtTheTorqueLimit) {
    PlantEffects p;
    p.ripple = 0.1;
    p.ripple_cycles = 1;
    p.gear_ratio = 1.0;
    p.current_lag_s = 0.3e-3;
    SimArm arm(one_joint(0.03, 0.07, 5.0), arm_options(p, 4));
    start_at(arm, kPi / 2.0);
    const double tau[1] = {4.8};
    for (int c = 0; c < 10; ++c) arm.step_period(tau);  // lag settled: e^{-10/0.3} of the gap left
    // The joint has turned by ~0.5 · 50 · (0.01 s)² = 2.5e-3 rad: sin ≥ 0.99999, 4.8 · 1.0999 > 5.
    EXPECT_DOUBLE_EQ(arm.applied_torques()[0], 5.0);
    EXPECT_DOUBLE_EQ(arm.mean_applied_torque(0), 5.0);
    EXPECT_DOUBLE_EQ(vdc::drv::saturate(-8.0, 5.0), -5.0);
    EXPECT_DOUBLE_EQ(vdc::drv::saturate(3.0, 0.0), 3.0);  // no limit given
}

// --- 3. Extra friction ----------------------------------------------------------------------

// A joint coasting at 1 rad/s under zero torque slows by (k_c + k_v ω) T / J per period; the
// extra Coulomb 0.1 and viscous 0.2 add (0.1 + 0.2 ω̄) T / J to that, ω̄ the period's mean speed
// (the two runs' speeds differ by < 1.5 %, so taking the plain run's mean costs < 0.5 % of the
// difference); tolerance 2 % of it.
TEST(PlantDrive, ExtraFrictionSlowsTheJointByTheDocumentedTorque) {
    auto robot = one_joint(0.03, 0.07);
    robot.modules[0].drive.coulomb = 0.4;
    robot.modules[0].drive.viscous = 0.8;
    const double J = 0.1, T = 1e-3;
    PlantEffects extra;
    extra.extra_coulomb = 0.1;
    extra.extra_viscous = 0.2;
    SimArm plain(robot, arm_options({})), more(robot, arm_options(extra));
    start_at(plain, 0.0, 1.0);
    start_at(more, 0.0, 1.0);
    const double tau[1] = {0.0};
    plain.step_period(tau);
    more.step_period(tau);
    const double w_mean = 0.5 * (1.0 + plain.velocity(0));
    const double expected = -(0.1 + 0.2 * w_mean) * T / J;
    const double got = more.velocity(0) - plain.velocity(0);
    EXPECT_NEAR(got, expected, 0.02 * std::abs(expected));
    // And the plain one lost what the file's friction says (MuJoCo's dry friction at speed is k_c).
    EXPECT_NEAR(plain.velocity(0) - 1.0, -(0.4 + 0.8 * w_mean) * T / J, 0.02 * (1.2 * T / J));
}

// --- 5. Elastic joint -----------------------------------------------------------------------

// A torque impulse on the motor of a free joint (no gravity, friction or spring damping): the
// deflection θ − q rings at ω = sqrt(k (1/J_m + 1/J_l)) (the rigid motion drops out of it).
// Measured from the zero crossings of the deflection sampled each period over 0.3 s (~33
// cycles): the crossing times are linearly interpolated between samples 1 ms apart (~9 per
// cycle), which errs by < 1e-5 s each; over the first-to-last span of ~0.29 s that is < 1e-4
// relative. The coupling's own frequency error is (ω h)²/24 with ω h = 0.069: 2e-4. Tolerance
// 0.3 %.
TEST(PlantElastic, ResonanceIsWhereTheStiffnessPutsIt) {
    PlantEffects p;
    p.joint_stiffness = 1e4;
    p.joint_damping = 0.0;
    p.gear_ratio = 100.0;
    const double Jm = 0.07, Jl = 0.03, T = 1e-3;
    SimArm arm(one_joint(Jl, Jm), arm_options(p, 10));
    start_at(arm, 0.0);
    const double omega = std::sqrt(p.joint_stiffness * (1.0 / Jm + 1.0 / Jl));
    EXPECT_NEAR(arm.elastic_frequency_bound(), omega, 1e-9 * omega);  // J_l from MuJoCo's mass matrix
    const double kick[1] = {1.0}, none[1] = {0.0};
    arm.step_period(kick);
    std::vector<double> crossings;
    double prev = arm.sensor_position(0) - arm.position(0);
    for (int c = 1; c <= 300; ++c) {
        arm.step_period(none);
        const double defl = arm.sensor_position(0) - arm.position(0);
        if ((prev < 0.0) != (defl < 0.0)) crossings.push_back(T * (c - 1 + prev / (prev - defl)));
        prev = defl;
    }
    ASSERT_GE(crossings.size(), 40u);
    const double half_period = (crossings.back() - crossings.front()) / static_cast<double>(crossings.size() - 1);
    const double measured = 1.0 / (2.0 * half_period);
    const double expected = omega / (2.0 * kPi);
    EXPECT_NEAR(measured, expected, 3e-3 * expected) << "measured " << measured << " Hz, expected " << expected;
    // The momentum of the impulse, 1e-3 N·m·s, is shared by both sides: the momentum-weighted
    // mean speed is 1e-3 / (J_m + J_l) = 0.01 rad/s. The staggered coupling conserves it only
    // to its own error (the two sides see the spring half a substep apart): 1 %.
    EXPECT_NEAR((Jm * arm.sensor_velocity(0) + Jl * arm.velocity(0)) / (Jm + Jl), 0.01, 0.01 * 0.01);
}

// A steady motor torque τ accelerates both sides at τ / (J_m + J_l) once the ringing has died
// out; the spring then carries the link's share J_l q̈, so it is deflected by J_l τ / ((J_m + J_l) k).
// With d = 2 the damping ratio is d / (2 sqrt(k J_eff)) = 0.069 at ω = 690 rad/s: after 0.3 s
// e^{-0.069·690·0.3} ≈ 6e-7 of the ringing is left. The splitting's own error: the link's spring
// is anchored at the motor's midpoint for a whole substep, which leaves the link's velocity
// behind the motor's by about v (ω_l h)² / 12 (ω_l = sqrt(k/J_l) = 577 rad/s, h = 50 µs:
// 7e-5 v); the damper then carries d times that, which takes d · 7e-5 · v / k = 8e-8 rad off
// the deflection at v = 6 rad/s: 0.14 %. Tolerance 0.5 %; the speeds agree to 2 (ω_l h)² / 12.
TEST(PlantElastic, SteadyTorqueDeflectsTheSpringByTheLinksShare) {
    PlantEffects p;
    p.joint_stiffness = 1e4;
    p.joint_damping = 2.0;
    SimArm arm(one_joint(0.03, 0.07), arm_options(p, 20));
    start_at(arm, 0.0);
    const double tau[1] = {2.0};
    for (int c = 0; c < 300; ++c) arm.step_period(tau);
    const double defl = arm.sensor_position(0) - arm.position(0);
    const double expected = 0.03 * 2.0 / (0.1 * p.joint_stiffness);
    EXPECT_NEAR(defl, expected, 5e-3 * expected);
    EXPECT_NEAR(arm.velocity(0), 20.0 * 0.3, 1e-3 * 6.0);  // momentum: τ t / (J_m + J_l)
    const double wlh = std::sqrt(1e4 / 0.03) * 50e-6;
    EXPECT_NEAR(arm.sensor_velocity(0), arm.velocity(0), 2.0 * wlh * wlh / 12.0 * arm.velocity(0));
}

}  // namespace
