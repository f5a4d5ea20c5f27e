// vdc-dynamics end to end: the binary's output on the shipped robots equals KDL's RNE plus
// drive terms (same tolerance as the core exactness test), and bad input exits with 2.
#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <sys/wait.h>
#include <unistd.h>

#include "kdl_reference.hpp"
#include "vdcbus/robot/robot_file.hpp"

namespace {

struct RunResult {
    int status;
    std::string out;
};

RunResult run(const std::string& args) {
    const std::string cmd = std::string(VDC_DYNAMICS_BIN) + " " + args + " 2>&1";
    FILE* p = popen(cmd.c_str(), "r");
    std::string out;
    char buf[4096];
    while (std::size_t n = fread(buf, 1, sizeof buf, p)) out.append(buf, n);
    const int st = pclose(p);
    return {WIFEXITED(st) ? WEXITSTATUS(st) : -1, out};
}

std::string write_file(const std::string& name, const std::string& text) {
    const std::string path = ::testing::TempDir() + name;
    std::ofstream(path) << text;
    return path;
}

void check_robot(const std::string& robot_file) {
    const vdc::RobotDescription robot = vdc::load_robot_file(robot_file);
    const std::size_t n = robot.modules.size();
    std::mt19937 rng(3);
    std::uniform_real_distribution<double> u(-2.0, 2.0);
    std::ostringstream csv;
    csv.precision(17);
    csv << "header\n";
    std::vector<std::vector<double>> states;
    for (int r = 0; r < 10; ++r) {
        std::vector<double> s(3 * n);
        for (auto& x : s) x = u(rng);
        states.push_back(s);
        for (std::size_t i = 0; i < s.size(); ++i) csv << (i ? "," : "") << s[i];
        csv << "\n";
    }
    // One file per test process: ctest -j runs the robots' tests side by side.
    const std::string states_file = write_file("states-" + std::to_string(::getpid()) + ".csv", csv.str());
    const RunResult r = run("--robot " + robot_file + " --states " + states_file);
    ASSERT_EQ(r.status, 0) << r.out;
    std::istringstream lines(r.out);
    std::string line;
    std::getline(lines, line);
    EXPECT_EQ(line.substr(0, 12), "tau_1,tau_2,");
    for (const auto& s : states) {
        ASSERT_TRUE(std::getline(lines, line));
        std::vector<double> q(s.begin(), s.begin() + n), qd(s.begin() + n, s.begin() + 2 * n), qdd(s.begin() + 2 * n, s.end());
        const auto want = vdc::test::reference_torques(robot.modules, robot.base_mount, robot.gravity, q, qd, qdd);
        std::istringstream cells(line);
        std::string cell;
        for (std::size_t k = 0; k < n; ++k) {
            ASSERT_TRUE(std::getline(cells, cell, ','));
            EXPECT_NEAR(std::stod(cell), want[k], 1e-9 * (1.0 + std::abs(want[k]))) << robot_file << " joint " << k + 1;
        }
    }
}

}  // namespace

TEST(VdcDynamics, Demo6MatchesKdl) { check_robot(std::string(VDCBUS_SOURCE_DIR) + "/robots/demo6.yaml"); }
TEST(VdcDynamics, Demo12MatchesKdl) { check_robot(std::string(VDCBUS_SOURCE_DIR) + "/robots/demo12.yaml"); }

TEST(VdcDynamics, BadInputExitsWithTwo) {
    const std::string robot = std::string(VDCBUS_SOURCE_DIR) + "/robots/demo6.yaml";
    RunResult r = run("--robot " + robot + " --states " + write_file("short.csv", "h\n1,2,3\n"));
    EXPECT_EQ(r.status, 2);
    EXPECT_NE(r.out.find("short.csv:2: 3 columns, expected 18"), std::string::npos) << r.out;
    EXPECT_EQ(r.out.find("tau_1"), std::string::npos) << "no partial output on bad input";

    std::string row = "h\n";
    for (int i = 0; i < 18; ++i) row += (i ? "," : "") + std::string(i == 4 ? "abc" : "0.1");
    r = run("--robot " + robot + " --states " + write_file("nan.csv", row + "\n"));
    EXPECT_EQ(r.status, 2);
    EXPECT_NE(r.out.find("nan.csv:2: column 5: 'abc' is not a finite number"), std::string::npos) << r.out;
    for (const char* bad : {"nan", "-inf", "1e999", "0.1x"}) {
        std::string rows = "h\n";
        for (int i = 0; i < 18; ++i) rows += (i ? "," : "") + std::string(i == 17 ? bad : "0.1");
        r = run("--robot " + robot + " --states " + write_file("nonfinite.csv", rows + "\n"));
        EXPECT_EQ(r.status, 2) << bad;
        EXPECT_NE(r.out.find("nonfinite.csv:2: column 18: '" + std::string(bad) + "' is not a finite number"),
                  std::string::npos)
            << r.out;
    }

    r = run("--robot " + write_file("bad.yaml", "name: x\n") + " --states " + write_file("ok.csv", "h\n"));
    EXPECT_EQ(r.status, 2);
    EXPECT_NE(r.out.find("bad.yaml"), std::string::npos) << r.out;

    r = run("--robot " + robot + " --states /nonexistent/states.csv");
    EXPECT_EQ(r.status, 2);
    EXPECT_NE(r.out.find("/nonexistent/states.csv: cannot open"), std::string::npos) << r.out;

    r = run("--states x.csv");
    EXPECT_EQ(r.status, 2);
}
