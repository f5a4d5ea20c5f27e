#include "rogue.hpp"

#include <sstream>
#include <stdexcept>

#include "naming.hpp"
#include "summary.hpp"

namespace vdc::hil {

std::vector<std::string> split_blanks(const std::string& s) {
    std::istringstream in(s);
    std::vector<std::string> v;
    std::string w;
    while (in >> w) v.push_back(w);
    return v;
}

std::string bus_mac_in(const std::string& ns) {
    const std::string out = run_checked({"ip", "-n", ns, "-o", "link", "show", bus_interface});
    const auto at = out.find("link/ether ");
    if (at == std::string::npos || out.size() < at + 11 + 17)
        throw std::runtime_error("no MAC of " + std::string(bus_interface) + " in namespace " + ns + ": " + out);
    return out.substr(at + 11, 17);
}

RogueStation::RogueStation(Topology& topo, pid_t owner, bool learning)
    : ns_(rogue_namespace(owner)), learning_(learning) {
    topo.add_station(ns_, rogue_host_link(owner), learning);
}

void RogueStation::start(const std::string& rogue_bin, const std::vector<std::string>& args,
                         const std::string& work_dir, const std::vector<std::string>& module_namespaces) {
    json_path_ = work_dir + "/rogue.json";
    std::vector<std::string> argv{rogue_bin};
    argv.insert(argv.end(), args.begin(), args.end());
    for (const std::string& a : {std::string("--interface"), std::string(bus_interface), std::string("--json"), json_path_})
        argv.push_back(a);
    // What a station on a switch could learn by watching (or stealing) the replies; given
    // here, since this bridge sends a module's replies to the master's port only. The rogue
    // keeps the first value given for a module, so ARGS can override these.
    for (std::size_t k = 0; k < module_namespaces.size(); ++k) {
        argv.push_back("--module-mac");
        argv.push_back(std::to_string(k + 1) + "=" + bus_mac_in(module_namespaces[k]));
    }
    child_ = std::make_unique<Child>("vdc-rogue", in_namespace(ns_, argv), work_dir + "/rogue.out");
    child_->start();
}

void RogueStation::stop(std::chrono::milliseconds grace) {
    if (child_) child_->stop(grace);
}

nlohmann::json RogueStation::report() {
    std::string err;
    nlohmann::json j = json_path_.empty() ? nlohmann::json(nullptr) : read_json_file(json_path_, &err);
    if (!j.is_object()) j = nlohmann::json{{"json_error", err}};
    j["namespace"] = ns_;
    j["bridge_learning"] = learning_;
    if (child_) {
        Child& c = *child_;
        const auto s = c.poll();
        j["exit"] = !s ? nlohmann::json(nullptr)
                       : s->exited ? nlohmann::json{{"exit_code", s->code}} : nlohmann::json{{"signal", s->signal}};
        j["command"] = join_command(c.argv());
        j["output_tail"] = c.log_tail(8);
    }
    return j;
}

}  // namespace vdc::hil
