#include "drives.hpp"

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <sstream>
#include <stdexcept>
#include <thread>

#include "naming.hpp"
#include "summary.hpp"

namespace vdc::hil {
namespace fs = std::filesystem;
namespace {

std::string num(double v) {
    std::ostringstream s;
    s.precision(17);
    s << v;
    return s.str();
}

bool file_contains(const std::string& path, const std::string& needle) {
    std::ifstream f(path);
    std::string all((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
    return all.find(needle) != std::string::npos;
}

}  // namespace

double DriveScalingUsed::position_step_rad() const {
    return 2.0 * std::numbers::pi / (counts_per_revolution * gear_ratio);
}

DriveScalingUsed drive_scaling_for(const ModuleDescriptor& m) {
    const DriveScaling& s = m.drive.scaling;
    DriveScalingUsed d;
    d.gear_ratio = s.gear_ratio;
    d.position_offset = s.position_offset;
    d.direction = s.direction;
    d.counts_per_revolution = s.counts_per_revolution > 0 ? s.counts_per_revolution : 1048576.0;
    d.rated_torque = s.rated_torque > 0 ? s.rated_torque : m.limits.torque / (3.0 * s.gear_ratio);
    // The limit must fit under 0x6072 whatever the file's rated torque is, or the drive would
    // clip the controller's torque and fault on over-current (EMCY 0x8311).
    const double needed = 1.1e3 * m.limits.torque / (d.rated_torque * d.gear_ratio);
    d.max_torque_per_mille = static_cast<unsigned>(std::min(32767.0, std::max(3300.0, std::ceil(needed))));
    return d;
}

void check_vcan_available(pid_t owner, const std::string& option) {
    (void)run_command({"modprobe", "-q", "vcan"});
    (void)run_command({"modprobe", "-q", "can-raw"});
    const std::string probe = drive_can_link(owner, 0);
    const CommandResult r = run_command({"ip", "link", "add", "dev", probe, "type", "vcan"});
    if (!r.status.ok())
        throw std::runtime_error(
            option + ": this kernel cannot make a vcan (virtual SocketCAN) link (`ip link add dev " + probe +
            " type vcan`: " + r.output.substr(0, r.output.find('\n')) +
            "); run it in User-Mode Linux: tools/uml/run-in-uml.sh --can -- build/bin/vdc-hil " + option + " ...");
    (void)run_command({"ip", "link", "del", "dev", probe});
}

void add_vcan(const std::string& link, int mtu) {
    run_checked({"ip", "link", "add", "dev", link, "type", "vcan"});
    run_checked({"ip", "link", "set", link, "mtu", std::to_string(mtu), "up"});
}

Drives::Drives(DriveOptions o, const std::vector<ModuleDescriptor>& modules) : o_(std::move(o)) {
    for (const auto& m : modules) scaling_.push_back(drive_scaling_for(m));
}

Drives::~Drives() { stop(); }

std::string Drives::file(int k, const char* ext) const {
    return (fs::path(o_.work_dir) / ("drive-" + std::to_string(k) + ext)).string();
}

std::string Drives::joint_uri() const {
    return "cia402:" + run_prefix(o_.owner) + "c{K}:" + std::to_string(kDriveNode);
}

void Drives::start() {
    const int n = static_cast<int>(scaling_.size());
    for (int k = 1; k <= n; ++k) {
        // Classic CAN (mtu 16): Cia402Joint and vdc-drive-sim speak classic frames only.
        const std::string link = drive_can_link(o_.owner, k);
        links_.push_back(link);  // deleted by stop() even if setting it up fails
        add_vcan(link, 16);
    }
    for (int k = 1; k <= n; ++k) {
        const DriveScalingUsed& s = scaling_[static_cast<std::size_t>(k - 1)];
        std::vector<std::string> argv;
        if (o_.cpu >= 0) argv = {"taskset", "-c", std::to_string(o_.cpu)};
        if (o_.priority > 0)
            for (const std::string& a : {std::string("chrt"), std::string("-f"), std::to_string(o_.priority)})
                argv.push_back(a);
        for (const std::string& a :
             {o_.drive_sim, std::string("--interface"), drive_can_link(o_.owner, k), std::string("--node"),
              std::to_string(kDriveNode), std::string("--segment"), o_.segment, std::string("--module"),
              std::to_string(k), std::string("--counts-per-rev"), num(s.counts_per_revolution), std::string("--gear"),
              num(s.gear_ratio), std::string("--position-offset"), num(s.position_offset), std::string("--direction"),
              std::to_string(s.direction), std::string("--rated-torque"), num(s.rated_torque),
              std::string("--max-torque"), std::to_string(s.max_torque_per_mille), std::string("--json"),
              file(k, ".json"), std::string("--log"), file(k, ".log")})
            argv.push_back(a);
        sims_.push_back(std::make_unique<Child>("vdc-drive-sim module " + std::to_string(k), argv, file(k, ".out")));
        sims_.back()->start();
        exits_.emplace_back();
    }
    // Cia402Joint resets each drive's communication and waits for its boot-up, so the sims
    // must be listening before the module host starts.
    const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(10);
    for (int k = 1; k <= n; ++k) {
        Child& c = *sims_[static_cast<std::size_t>(k - 1)];
        while (!file_contains(c.log_path(), "boot-up sent")) {
            if (auto s = c.poll())
                throw std::runtime_error(c.name() + " (pid " + std::to_string(c.pid()) + ") exited during start-up (" +
                                         s->text() + "): " + c.log_tail(5));
            if (std::chrono::steady_clock::now() > until)
                throw std::runtime_error(c.name() + " did not send its boot-up within 10 s: " + c.log_tail(5));
            std::this_thread::sleep_for(std::chrono::milliseconds(5));
        }
    }
}

std::optional<std::string> Drives::exited() {
    for (auto& c : sims_)
        if (auto s = c->poll())
            return c->name() + " (pid " + std::to_string(c->pid()) + ") exited early (" + s->text() +
                   "); last output: " + c->log_tail(5);
    return std::nullopt;
}

std::vector<std::string> Drives::stop() {
    for (std::size_t i = 0; i < sims_.size(); ++i)
        if (sims_[i] && !exits_[i]) exits_[i] = sims_[i]->stop(std::chrono::milliseconds(2000));
    for (const auto& l : links_) {
        const CommandResult r = run_command({"ip", "link", "del", "dev", l});
        if (!r.status.ok() && fs::exists(fs::path("/sys/class/net") / l))
            problems_.push_back("ip link del " + l + ": " + r.output);
    }
    links_.clear();
    return problems_;
}

nlohmann::json Drives::report() const {
    nlohmann::json out = nlohmann::json::array();
    for (std::size_t i = 0; i < scaling_.size(); ++i) {
        const DriveScalingUsed& s = scaling_[i];
        const int k = static_cast<int>(i + 1);
        nlohmann::json d{{"module", k},
                         {"interface", drive_can_link(o_.owner, k)},
                         {"node", kDriveNode},
                         {"scaling",
                          {{"counts_per_revolution", s.counts_per_revolution},
                           {"gear_ratio", s.gear_ratio},
                           {"position_offset", s.position_offset},
                           {"direction", s.direction},
                           {"rated_torque", s.rated_torque},
                           {"max_torque_per_mille", s.max_torque_per_mille},
                           {"torque_step_nm", s.torque_step_nm()},
                           {"position_step_rad", s.position_step_rad()}}}};
        if (i < exits_.size() && exits_[i])
            d["exit"] = exits_[i]->exited ? nlohmann::json{{"exit_code", exits_[i]->code}}
                                          : nlohmann::json{{"signal", exits_[i]->signal}};
        std::string err;
        nlohmann::json sim = read_json_file(file(k, ".json"), &err);
        d["sim"] = sim.is_object() ? sim : nlohmann::json(nullptr);
        if (!sim.is_object()) d["sim_json_error"] = err;
        out.push_back(d);
    }
    return out;
}

}  // namespace vdc::hil
