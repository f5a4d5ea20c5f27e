// vdc-dynamics: the exactness check as a tool. For each state (q, q̇, q̈) it prints the torques
// the distributed VDC law commands with parameter estimates equal to the robot file's values,
// q_d = q, q̇_d = q̇, q̈_d = q̈ and analytic accelerations. It runs the daemons' module-side and
// master-side code (core/in_process_arm.hpp), with Communications A-D passed in-process.
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "vdcbus/core/in_process_arm.hpp"
#include "vdcbus/robot/robot_file.hpp"
#include "vdcbus/support/command_line.hpp"
#include "vdcbus/support/json_output.hpp"
#include "vdcbus/support/number_field.hpp"
#include "vdcbus/support/program_log.hpp"

namespace {

constexpr int kBadInput = 2;

struct InputError : std::runtime_error {
    using std::runtime_error::runtime_error;
};

// One CSV row of 3n finite numbers (support::parse_csv_numbers names the file, line and column).
std::vector<double> parse_row(const std::string& line, std::size_t expected, const std::string& file, int line_no) {
    const std::size_t columns = vdc::support::split_csv_line(line).size();
    if (columns != expected)
        throw InputError(file + ":" + std::to_string(line_no) + ": " + std::to_string(columns) +
                         " columns, expected " + std::to_string(expected) + " (q_1..q_n, qd_1..qd_n, qdd_1..qdd_n for n = " +
                         std::to_string(expected / 3) + " modules)");
    try {
        return vdc::support::parse_csv_numbers(line, file, static_cast<std::size_t>(line_no));
    } catch (const vdc::support::NumberFieldError& e) {
        throw InputError(e.what());
    }
}

}  // namespace

int main(int argc, char** argv) {
    CLI::App app{
        "vdc-dynamics: torques of the distributed VDC law (exact parameters, zero tracking error, analytic\n"
        "accelerations) for each state in STATES.csv, computed by the module-side and master-side code the\n"
        "daemons run. Output: a header tau_1,...,tau_n and one row per state, 17 significant digits.\n"
        "Exit status 2 on bad input."};
    std::string robot_path, states_path, json_file;
    app.add_option("--robot", robot_path, "robot file (YAML, see docs/robot-file.md)")->required();
    app.add_option("--states", states_path,
                   "CSV: a header line, then rows of 3n numbers q_1..q_n, qd_1..qd_n, qdd_1..qdd_n (rad, rad/s, rad/s^2)")
        ->required();
    app.add_option("--json", json_file,
                   "also write the torques as JSON to FILE ('-': stdout, instead of the CSV): "
                   "{robot, states, joints, tau: [[tau_1..tau_n] per state]}");
    vdc::support::add_version_flag(app, "vdc-dynamics");
    if (const auto rc = vdc::support::parse_command_line(app, argc, argv)) return *rc;
    vdc::support::make_program_logger("vdc-dynamics");

    try {
        const vdc::RobotDescription robot = vdc::load_robot_file(robot_path);
        const std::size_t n = robot.modules.size();
        std::ifstream in(states_path);
        if (!in) throw InputError(states_path + ": cannot open: " + std::strerror(errno));

        vdc::ControlGains gains = robot.control;
        gains.adaptation = false;  // estimates stay equal to the file's values
        const double dt = 1e-3;    // unused with analytic accelerations and no adaptation
        vdc::InProcessArm arm = vdc::make_in_process_arm(robot.modules, robot.gravity, robot.base_mount, gains, dt);

        std::string line;
        int line_no = 0;
        if (!std::getline(in, line)) throw InputError(states_path + ": empty file (expected a header line)");
        ++line_no;
        std::vector<std::vector<double>> torques;
        std::vector<double> q(n), qd(n), tau(n);
        std::vector<vdc::JointSetpoint> desired(n);
        while (std::getline(in, line)) {
            ++line_no;
            if (line.find_first_not_of(" \t\r") == std::string::npos) continue;  // blank lines
            const auto row = parse_row(line, 3 * n, states_path, line_no);
            for (std::size_t k = 0; k < n; ++k) {
                q[k] = row[k];
                qd[k] = row[n + k];
                desired[k] = {row[k], row[n + k], row[2 * n + k]};
            }
            vdc::run_cycle(arm, q, qd, desired, /*analytic=*/true, dt, tau);
            torques.push_back(tau);
        }
        // Print only once every row parsed: bad input produces no partial table.
        if (!json_file.empty()) {
            nlohmann::ordered_json j{{"robot", robot_path}, {"states", states_path}, {"joints", n}, {"tau", torques}};
            vdc::support::write_json(j, json_file);  // doubles as the shortest text that reads back the same
            if (json_file == "-") return 0;
        }
        for (std::size_t k = 0; k < n; ++k) std::printf("%stau_%zu", k ? "," : "", k + 1);
        std::printf("\n");
        for (const auto& t : torques) {
            for (std::size_t k = 0; k < n; ++k) std::printf("%s%.17g", k ? "," : "", t[k]);
            std::printf("\n");
        }
        return 0;
    } catch (const vdc::RobotFileError& e) {
        spdlog::error("{}", e.what());
        return kBadInput;
    } catch (const InputError& e) {
        spdlog::error("{}", e.what());
        return kBadInput;
    } catch (const std::runtime_error& e) {  // --json FILE could not be written
        spdlog::error("{}", e.what());
        return 1;
    }
}
