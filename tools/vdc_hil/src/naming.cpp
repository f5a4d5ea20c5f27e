#include "naming.hpp"

#include <fstream>
#include <regex>

namespace vdc::hil {

std::string run_prefix(pid_t pid) { return "vdc" + std::to_string(pid); }
std::string master_namespace(pid_t pid) { return run_prefix(pid) + "-m"; }
std::string module_namespace(pid_t pid, int k) { return run_prefix(pid) + "-k" + std::to_string(k); }
std::string master_host_link(pid_t pid) { return run_prefix(pid) + "hm"; }
std::string module_host_link(pid_t pid, int k) { return run_prefix(pid) + "h" + std::to_string(k); }
std::string rogue_namespace(pid_t pid) { return run_prefix(pid) + "-r"; }
std::string rogue_host_link(pid_t pid) { return run_prefix(pid) + "hr"; }
std::string shm_name(pid_t pid) { return run_prefix(pid) + "-arm"; }
std::string impair_link(pid_t pid, int k) { return run_prefix(pid) + (k == 0 ? "im" : "i" + std::to_string(k)); }
std::string impair_bridge_port(pid_t pid, int k) { return run_prefix(pid) + (k == 0 ? "jm" : "j" + std::to_string(k)); }
std::string drive_can_link(pid_t pid, int k) { return run_prefix(pid) + "c" + std::to_string(k); }
std::string arm_can_link(pid_t pid) { return run_prefix(pid) + "cb"; }
std::string bridge_alias(pid_t pid) { return "vdc-hil:" + std::to_string(pid); }

std::optional<pid_t> owner_of_name(const std::string& name) {
    static const std::regex re("^vdc([0-9]{1,7})(-m|-k[0-9]{1,2}|-r|hm|h[0-9]{1,2}|hr|[ij]m|[ij][0-9]{1,2}|c[0-9]{1,2}|cb|-arm)$");
    std::smatch m;
    if (!std::regex_match(name, m, re)) return std::nullopt;
    return static_cast<pid_t>(std::stol(m[1].str()));
}

std::optional<pid_t> owner_of_alias(const std::string& alias) {
    static const std::regex re("^vdc-hil:([0-9]{1,7})$");
    std::smatch m;
    if (!std::regex_match(alias, m, re)) return std::nullopt;
    return static_cast<pid_t>(std::stol(m[1].str()));
}

bool hil_process_alive(pid_t pid) {
    std::ifstream f("/proc/" + std::to_string(pid) + "/comm");
    std::string comm;
    // Every program that builds a Topology of this scheme (comm is cut to 15 characters).
    return f && std::getline(f, comm) &&
           (comm == "vdc-hil" || comm == "bench_hil_floor" || comm == "test_hil_floor" || comm == "test_hil");
}

}  // namespace vdc::hil
