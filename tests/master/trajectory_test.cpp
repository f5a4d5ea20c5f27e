// Trajectories: values at the start and derivatives against central finite differences.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <unistd.h>

#include "vdcbus/master/trajectory.hpp"

using namespace vdc;
using namespace vdc::master;

namespace {
// Central differences of q_d and q̇_d at t with step h: error O(h²·|q'''|). With h = 1e-4 s and
// |q'''| ≲ A(2πf)³ ≈ 10 rad/s³ for these motions, the truncation error is ~1e-7; the round-off
// of q/h (q ~ 1 rad, ε ~ 1e-16) is ~1e-12/h² · ... ≲ 1e-6 for q̈. 1e-5 covers both.
void expect_consistent(const Trajectory& tr, double t, double tol = 1e-5) {
    const std::size_t n = tr.joints();
    std::vector<JointSetpoint> a(n), b(n), c(n);
    const double h = 1e-4;
    tr.evaluate(t - h, a);
    tr.evaluate(t, b);
    tr.evaluate(t + h, c);
    for (std::size_t k = 0; k < n; ++k) {
        EXPECT_NEAR(b[k].velocity, (c[k].position - a[k].position) / (2 * h), tol) << "joint " << k << " t " << t;
        EXPECT_NEAR(b[k].acceleration, (c[k].velocity - a[k].velocity) / (2 * h), tol) << "joint " << k << " t " << t;
    }
}
}  // namespace

TEST(Trajectory, StandardStartsAtQ0AtRestAndHasDocumentedParameters) {
    TrajectoryOptions o;
    Trajectory tr(o, 6);
    const std::vector<double> q0{0.1, -0.2, 0.3, 0.0, 0.5, -0.6};
    tr.start(q0);
    std::vector<JointSetpoint> s(6);
    tr.evaluate(0.0, s);
    for (std::size_t k = 0; k < 6; ++k) {
        EXPECT_DOUBLE_EQ(s[k].position, q0[k]);
        EXPECT_DOUBLE_EQ(s[k].velocity, 0.0);
        EXPECT_DOUBLE_EQ(tr.amplitude(k), 0.1);
        EXPECT_DOUBLE_EQ(tr.frequency(k), 0.25 + 0.05 * static_cast<double>(k));
    }
    // Half a period of joint 1 (2 s): q = q0 + 2A.
    tr.evaluate(2.0, s);
    EXPECT_NEAR(s[0].position, q0[0] + 0.2, 1e-12);
    for (double t : {0.3, 1.1, 2.7, 7.9}) expect_consistent(tr, t);
    // Within demo6's 2 rad/s: peak q̇ = A·2πf_max.
    EXPECT_LT(0.1 * 2 * M_PI * tr.frequency(5), 2.0);
}

TEST(Trajectory, StandardScalesAmplitudeForLongChains) {
    Trajectory tr(TrajectoryOptions{}, 12);
    EXPECT_DOUBLE_EQ(tr.amplitude(0), 0.025);  // 0.1 · (6/12)²
}

TEST(Trajectory, SineQuinticHoldDerivatives) {
    TrajectoryOptions o;
    o.kind = TrajectoryKind::sine;
    Trajectory sine(o, 3);
    sine.start(std::vector<double>{0.1, 0.2, 0.3});
    std::vector<JointSetpoint> s(3);
    sine.evaluate(0.0, s);
    EXPECT_DOUBLE_EQ(s[1].position, 0.2);
    EXPECT_DOUBLE_EQ(s[1].velocity, 0.0);
    for (double t : {0.2, 0.7, 1.5, 3.3}) expect_consistent(sine, t);

    o.kind = TrajectoryKind::quintic;
    Trajectory quintic(o, 3);
    quintic.start(std::vector<double>{0.0, 1.0, -1.0});
    for (double t : {0.4, 1.5, 2.9}) expect_consistent(quintic, t);
    quintic.evaluate(o.quintic_duration_s + 1.0, s);
    EXPECT_DOUBLE_EQ(s[1].position, 1.0 + o.quintic_delta);
    EXPECT_DOUBLE_EQ(s[1].velocity, 0.0);

    o.kind = TrajectoryKind::hold;
    Trajectory hold(o, 3);
    hold.start(std::vector<double>{0.5, 0.6, 0.7});
    hold.evaluate(5.0, s);
    EXPECT_DOUBLE_EQ(s[2].position, 0.7);
}

TEST(Trajectory, CsvCubicPassesThroughKnotsWithSmoothDerivatives) {
    TrajectoryOptions o;
    o.kind = TrajectoryKind::csv;
    o.csv_approach_s = 1.0;
    for (int i = 0; i <= 20; ++i) {
        o.table.t.push_back(0.1 * i);
    }
    o.table.q.assign(2, {});
    for (double t : o.table.t) {
        o.table.q[0].push_back(std::sin(t));
        o.table.q[1].push_back(0.5 * t * t);
    }
    Trajectory tr(o, 2);
    tr.start(std::vector<double>{0.0, 0.0});
    std::vector<JointSetpoint> s(2);
    tr.evaluate(1.0 + 0.7, s);  // knot 7
    EXPECT_NEAR(s[0].position, std::sin(0.7), 1e-12);
    EXPECT_NEAR(s[1].position, 0.5 * 0.49, 1e-12);
    // Between knots (away from the natural-spline ends) the spline follows sin: its error for
    // knot spacing 0.1 is ≲ h⁴/384·|f''''| ~ 3e-7 in q and ~1e-3 in q̇ near the ends; 1e-3 in q̇ mid-table.
    tr.evaluate(1.0 + 1.05, s);
    EXPECT_NEAR(s[0].position, std::sin(1.05), 1e-5);
    EXPECT_NEAR(s[0].velocity, std::cos(1.05), 1e-3);
    for (double t : {1.33, 1.77, 2.41}) expect_consistent(tr, t, 1e-4);
    // Approach: starts at q0 = 0 at rest.
    tr.evaluate(0.0, s);
    EXPECT_DOUBLE_EQ(s[0].position, 0.0);
    EXPECT_DOUBLE_EQ(s[0].velocity, 0.0);
}

TEST(Trajectory, CsvWrongJointCountIsRejected) {
    TrajectoryOptions o;
    o.kind = TrajectoryKind::csv;
    o.table.t = {0.0, 1.0};
    o.table.q = {{0.0, 1.0}};
    o.table.source = "x.csv";
    EXPECT_THROW(Trajectory(o, 2), std::invalid_argument);
}

TEST(Trajectory, CsvFileIsReadAndBadRowsNameTheLine) {
    const std::string path = "/tmp/vdc_traj_" + std::to_string(::getpid()) + ".csv";
    {
        std::FILE* f = std::fopen(path.c_str(), "w");
        std::fputs("t,q1,q2\n# comment\n0,0.1,0.2\n0.5,0.3,0.4\n1.0,0.5,0.6\n", f);
        std::fclose(f);
    }
    const TrajectoryTable tb = load_trajectory_csv(path);
    ASSERT_EQ(tb.t.size(), 3u);
    ASSERT_EQ(tb.q.size(), 2u);
    EXPECT_DOUBLE_EQ(tb.q[1][2], 0.6);
    {
        std::FILE* f = std::fopen(path.c_str(), "w");
        std::fputs("0,0.1\n0.5,0.3\n0.4,0.5\n", f);
        std::fclose(f);
    }
    try {
        load_trajectory_csv(path);
        FAIL() << "decreasing t accepted";
    } catch (const std::runtime_error& e) {
        EXPECT_NE(std::string(e.what()).find(path + ":3"), std::string::npos) << e.what();
    }
    std::remove(path.c_str());
}

// A non-finite or malformed set-point stops start-up with the file, line and column; it never
// reaches the control law. The header line (no numeric field) is still skipped.
TEST(Trajectory, CsvNonFiniteOrMalformedNumbersAreRejectedWithLineAndColumn) {
    const std::string path = "/tmp/vdc_traj_bad_" + std::to_string(::getpid()) + ".csv";
    const std::pair<const char*, const char*> cases[] = {
        {"t,q1\n0,0.1\n0.5,nan\n", ":3: column 2: 'nan' is not a finite number"},
        {"t,q1\n0,inf\n", ":2: column 2: 'inf' is not a finite number"},
        {"0,-inf\n1,0\n", ":1: column 2: '-inf' is not a finite number"},
        {"t,q1\n0,1e999\n", ":2: column 2: '1e999' is not a finite number"},
        {"t,q1\n0,0.1\n0.5,0.2rad\n", ":3: column 2: '0.2rad' is not a finite number"},
        {"t,q1\n0,0.1\n0.5,\n", ":3: column 2: '' is not a finite number"},
        {"nan,0.1\n1,0.2\n", ":1: column 1: 'nan' is not a finite number"},  // not taken for a header
        {"t,q1\n0,0.1\nt,q1\n", ":3: not a row of numbers"},
    };
    for (const auto& [text, expected] : cases) {
        {
            std::FILE* f = std::fopen(path.c_str(), "w");
            std::fputs(text, f);
            std::fclose(f);
        }
        try {
            load_trajectory_csv(path);
            ADD_FAILURE() << "accepted: " << text;
        } catch (const std::runtime_error& e) {
            EXPECT_NE(std::string(e.what()).find(path + expected), std::string::npos) << e.what();
        }
    }
    std::remove(path.c_str());
}
