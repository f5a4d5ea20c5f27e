#include "vdcbus/drivers/sim_report.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <stdexcept>

namespace vdc::drv {
namespace {

std::string num(double v) {
    if (!std::isfinite(v)) return "null";
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.15g", v);  // short when it round-trips, else 17 digits
    if (std::strtod(buf, nullptr) != v) std::snprintf(buf, sizeof buf, "%.17g", v);
    return buf;
}

std::string quoted(const std::string& s) {
    std::string out = "\"";
    for (char c : s) {
        if (c == '"' || c == '\\') out += '\\';
        if (static_cast<unsigned char>(c) < 0x20) {
            char buf[8];
            std::snprintf(buf, sizeof buf, "\\u%04x", c);
            out += buf;
            continue;
        }
        out += c;
    }
    return out + "\"";
}

std::string vec3(const Vec3& v) { return "[" + num(v[0]) + ", " + num(v[1]) + ", " + num(v[2]) + "]"; }

std::string mat3(const Mat3& m) {
    return "[" + vec3(m.row(0).transpose()) + ", " + vec3(m.row(1).transpose()) + ", " + vec3(m.row(2).transpose()) + "]";
}

std::string body(const RigidBody& b) {
    return "{\"mass\": " + num(b.mass) + ", \"com\": " + vec3(b.com) + ", \"inertia\": " + mat3(b.inertia) + "}";
}

template <class T>
std::string list(const std::vector<T>& v) {
    std::string s = "[";
    for (std::size_t i = 0; i < v.size(); ++i) s += (i ? ", " : "") + num(static_cast<double>(v[i]));
    return s + "]";
}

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

std::string summary_json(const SimRunInfo& info, const RobotDescription& truth, const SimRunSummary& sum) {
    std::string j = "{\n";
    j += "  \"robot_file\": " + quoted(info.robot_file) + ",\n";
    j += "  \"robot\": " + quoted(truth.name) + ",\n";
    j += "  \"modules\": " + std::to_string(truth.modules.size()) + ",\n";
    j += "  \"shm\": " + quoted(info.shm) + ",\n";
    j += "  \"clock\": " + quoted(info.clock) + ",\n";
    j += "  \"rate_hz\": " + num(info.rate_hz) + ",\n";
    j += "  \"substeps\": " + std::to_string(info.substeps) + ",\n";
    j += "  \"timestep_s\": " + num(info.timestep_s) + ",\n";
    j += "  \"integrator\": " + quoted(info.integrator) + ",\n";
    j += "  \"perturb\": " + num(info.perturb) + ",\n";
    j += "  \"seed\": " + std::to_string(info.seed) + ",\n";
    j += "  \"cycles\": " + std::to_string(sum.cycles) + ",\n";
    j += "  \"sim_time_s\": " + num(sum.sim_time_s) + ",\n";
    j += "  \"wall_time_s\": " + num(sum.wall_time_s) + ",\n";
    j += "  \"overruns\": " + std::to_string(sum.overruns) + ",\n";
    j += "  \"step_wakes\": " + std::to_string(sum.step_wakes) + ",\n";
    j += "  \"missed_commands\": " + list(sum.missed_commands) + ",\n";
    j += "  \"saturated\": " + list(sum.saturated) + ",\n";
    j += "  \"commands\": " + list(sum.commands) + ",\n";
    j += "  \"final_q\": " + list(sum.final_q) + ",\n";
    double worst_off = 0.0, worst_last = 0.0;
    j += "  \"torque_off\": [";
    for (std::size_t k = 0; k < sum.torque_off.size(); ++k) {
        const auto& t = sum.torque_off[k];
        worst_off = std::max(worst_off, t.max_disable_to_zero_s);
        worst_last = std::max(worst_last, t.max_last_command_to_zero_s);
        j += std::string(k ? ", " : "") + "{\"events\": " + std::to_string(t.events) +
             ", \"max_disable_to_zero_s\": " + num(t.max_disable_to_zero_s) +
             ", \"max_last_command_to_zero_s\": " + num(t.max_last_command_to_zero_s) + "}";
    }
    j += "],\n";
    j += "  \"max_disable_to_zero_s\": " + num(worst_off) + ",\n";
    j += "  \"max_last_command_to_zero_s\": " + num(worst_last) + ",\n";
    j += "  \"gravity\": " + vec3(truth.gravity) + ",\n";
    j += "  \"true_parameters\": [\n";
    for (std::size_t k = 0; k < truth.modules.size(); ++k) {
        const auto& m = truth.modules[k];
        j += "    {\"name\": " + quoted(m.name) + ", \"proximal_link\": " + body(m.proximal_link) +
             ", \"distal_link\": " + body(m.distal_link) + ", \"drive\": {\"rotor_inertia\": " +
             num(m.drive.rotor_inertia) + ", \"coulomb\": " + num(m.drive.coulomb) + ", \"viscous\": " +
             num(m.drive.viscous) + ", \"offset\": " + num(m.drive.offset) + "}}" +
             (k + 1 < truth.modules.size() ? "," : "") + "\n";
    }
    j += "  ]\n}\n";
    return j;
}

}  // namespace vdc::drv
