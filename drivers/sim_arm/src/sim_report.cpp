#include "vdcbus/drivers/sim_report.hpp"

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <stdexcept>

namespace vdc::drv {
namespace {

using nlohmann::ordered_json;

ordered_json vec3(const Vec3& v) { return {v[0], v[1], v[2]}; }

ordered_json mat3(const Mat3& m) { return {vec3(m.row(0).transpose()), vec3(m.row(1).transpose()), vec3(m.row(2).transpose())}; }

ordered_json body(const RigidBody& b) { return {{"mass", b.mass}, {"com", vec3(b.com)}, {"inertia", mat3(b.inertia)}}; }

}  // namespace

void write_text_file(const std::string& path, const std::string& text) {
    std::ofstream f(path, std::ios::binary | std::ios::trunc);
    if (!f) throw std::runtime_error("cannot write " + path + ": " + std::strerror(errno));
    f << text;
    f.close();
    if (!f) throw std::runtime_error("writing " + path + " failed: " + std::strerror(errno));
}

void write_truth_csv(const std::string& path, int n, const std::vector<double>& rows) {
    std::string s = "t";
    for (const char* p : {"q", "qd", "tau"})
        for (int k = 1; k <= n; ++k) s += std::string(",") + p + std::to_string(k);
    s += "\n";
    const std::size_t width = static_cast<std::size_t>(1 + 3 * n);
    char buf[32];
    for (std::size_t r = 0; r + width <= rows.size(); r += width) {
        for (std::size_t c = 0; c < width; ++c) {
            std::snprintf(buf, sizeof buf, "%.17g", rows[r + c]);
            if (c) s += ',';
            s += buf;
        }
        s += '\n';
    }
    write_text_file(path, s);
}

nlohmann::ordered_json summary_json(const SimRunInfo& info, const RobotDescription& truth, const SimRunSummary& sum) {
    ordered_json torque_off = ordered_json::array();
    double worst_off = 0.0, worst_last = 0.0;
    for (const auto& t : sum.torque_off) {
        worst_off = std::max(worst_off, t.max_disable_to_zero_s);
        worst_last = std::max(worst_last, t.max_last_command_to_zero_s);
        torque_off.push_back({{"events", t.events},
                              {"max_disable_to_zero_s", t.max_disable_to_zero_s},
                              {"max_last_command_to_zero_s", t.max_last_command_to_zero_s},
                              {"watchdog_trips", t.watchdog_trips},
                              {"max_last_command_to_trip_s", t.max_last_command_to_trip_s}});
    }
    ordered_json true_parameters = ordered_json::array();
    for (const auto& m : truth.modules)
        true_parameters.push_back({{"name", m.name},
                                   {"proximal_link", body(m.proximal_link)},
                                   {"distal_link", body(m.distal_link)},
                                   {"drive",
                                    {{"rotor_inertia", m.drive.rotor_inertia},
                                     {"coulomb", m.drive.coulomb},
                                     {"viscous", m.drive.viscous},
                                     {"offset", m.drive.offset}}}});
    return {
        {"robot_file", info.robot_file},
        {"robot", truth.name},
        {"modules", truth.modules.size()},
        {"shm", info.shm},
        {"clock", info.clock},
        {"rate_hz", info.rate_hz},
        {"substeps", info.substeps},
        {"timestep_s", info.timestep_s},
        {"integrator", info.integrator},
        {"perturb", info.perturb},
        {"seed", info.seed},
        {"cycles", sum.cycles},
        {"sim_time_s", sum.sim_time_s},
        {"wall_time_s", sum.wall_time_s},
        {"overruns", sum.overruns},
        {"step_wakes", sum.step_wakes},
        {"missed_commands", sum.missed_commands},
        {"saturated", sum.saturated},
        {"commands", sum.commands},
        {"final_q", sum.final_q},
        {"torque_off", torque_off},
        {"max_disable_to_zero_s", worst_off},
        {"max_last_command_to_zero_s", worst_last},
        {"gravity", vec3(truth.gravity)},
        {"true_parameters", true_parameters},
    };
}

nlohmann::ordered_json plant_json(const std::string& preset, const PlantEffects& p) {
    return {{"preset", preset},
            {"gear_ratio", p.gear_ratio},
            {"encoder_lines", p.encoder_lines},
            {"encoder_edges", p.encoder_edges},
            {"encoder_step_rad", p.encoder_step()},
            {"position_noise_rad", p.position_noise},
            {"torque_noise_nm", p.torque_noise},
            {"extra_coulomb_nm", p.extra_coulomb},
            {"extra_viscous_nms", p.extra_viscous},
            {"ripple", p.ripple},
            {"ripple_cycles", p.ripple_cycles},
            {"joint_stiffness_nm_per_rad", p.joint_stiffness},
            {"joint_damping_nms", p.joint_damping},
            {"current_lag_s", p.current_lag_s},
            {"seed", p.seed}};
}

}  // namespace vdc::drv
