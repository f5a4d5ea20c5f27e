#include "debris.hpp"

#include <signal.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>
#include <stdexcept>
#include <thread>

#include "naming.hpp"
#include "process.hpp"

namespace vdc::hil {
namespace fs = std::filesystem;
namespace {

std::string read_first_line(const fs::path& p) {
    std::ifstream f(p);
    std::string s;
    std::getline(f, s);
    return s;
}

bool matches(std::optional<pid_t> found, std::optional<pid_t> owner) {
    return found && (!owner || *found == *owner);
}

std::vector<std::string> dir_names(const fs::path& dir) {
    std::vector<std::string> v;
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(dir, ec)) v.push_back(e.path().filename().string());
    return v;
}

// The run a process belongs to: a command-line token "vdc<pid>-arm" or "sim:vdc<pid>-arm", or
// a forwarder's link "vdc<pid>i<K>" / "vdc<pid>im" (vdc-impair of --impair).
std::optional<pid_t> process_owner(pid_t pid) {
    std::ifstream f("/proc/" + std::to_string(pid) + "/cmdline", std::ios::binary);
    std::string all((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
    std::size_t start = 0;
    while (start < all.size()) {
        std::size_t end = all.find('\0', start);
        if (end == std::string::npos) end = all.size();
        std::string tok = all.substr(start, end - start);
        if (tok.rfind("sim:", 0) == 0) tok = tok.substr(4);
        if (auto o = owner_of_name(tok); o && tok.size() > 4 && tok.compare(tok.size() - 4, 4, "-arm") == 0) return o;
        // vdc-impair of --impair: its --b is the run's vdc<pid>i<K> / vdc<pid>im.
        if (auto o = owner_of_name(tok); o && tok[run_prefix(*o).size()] == 'i') return o;
        start = end + 1;
    }
    return std::nullopt;
}

}  // namespace

std::string Leftovers::describe() const {
    std::ostringstream s;
    auto list = [&](const char* what, const std::vector<std::string>& v) {
        if (v.empty()) return;
        s << what << ":";
        for (const auto& x : v) s << " " << x;
        s << "; ";
    };
    list("namespaces", namespaces);
    list("links", links);
    list("bridges", bridges);
    list("shm", shm);
    if (!processes.empty()) {
        s << "processes:";
        for (pid_t p : processes) s << " " << p;
        s << "; ";
    }
    std::string out = s.str();
    if (out.size() >= 2) out.resize(out.size() - 2);
    return out.empty() ? "nothing" : out;
}

Leftovers scan_leftovers(std::optional<pid_t> owner) {
    Leftovers l;
    for (const auto& n : dir_names("/run/netns"))
        if (matches(owner_of_name(n), owner)) l.namespaces.push_back(n);
    for (const auto& n : dir_names("/sys/class/net")) {
        if (matches(owner_of_name(n), owner)) l.links.push_back(n);
        else if (matches(owner_of_alias(read_first_line(fs::path("/sys/class/net") / n / "ifalias")), owner))
            l.bridges.push_back(n);
    }
    for (const auto& n : dir_names("/dev/shm"))
        if (matches(owner_of_name(n), owner)) l.shm.push_back(n);
    const pid_t self = ::getpid();
    for (const auto& n : dir_names("/proc")) {
        if (n.find_first_not_of("0123456789") != std::string::npos) continue;
        const pid_t p = static_cast<pid_t>(std::stol(n));
        if (p == self) continue;
        if (matches(process_owner(p), owner)) l.processes.push_back(p);
    }
    return l;
}

std::vector<std::string> remove_stale_debris() {
    std::vector<std::string> removed;
    const Leftovers all = scan_leftovers(std::nullopt);
    auto stale = [](const std::optional<pid_t>& o) { return o && !hil_process_alive(*o); };
    // Processes first: those in a stale namespace, and those naming a stale segment.
    std::vector<pid_t> victims;
    for (const auto& ns : all.namespaces) {
        if (!stale(owner_of_name(ns))) continue;
        auto r = run_command({"ip", "netns", "pids", ns});
        std::istringstream in(r.output);
        pid_t p;
        while (in >> p) victims.push_back(p);
    }
    for (pid_t p : all.processes)
        if (stale(process_owner(p))) victims.push_back(p);
    for (pid_t p : victims) {
        if (::kill(p, SIGKILL) == 0) removed.push_back("process " + std::to_string(p));
    }
    if (!victims.empty()) std::this_thread::sleep_for(std::chrono::milliseconds(100));
    for (const auto& ns : all.namespaces) {
        if (!stale(owner_of_name(ns))) continue;
        if (run_command({"ip", "netns", "del", ns}).status.ok()) removed.push_back("namespace " + ns);
    }
    for (const auto& l : all.links) {
        if (!stale(owner_of_name(l))) continue;
        if (!fs::exists(fs::path("/sys/class/net") / l)) continue;  // went with its namespace
        if (run_command({"ip", "link", "del", l}).status.ok()) removed.push_back("link " + l);
    }
    for (const auto& b : all.bridges) {
        if (!stale(owner_of_alias(read_first_line(fs::path("/sys/class/net") / b / "ifalias")))) continue;
        if (run_command({"ip", "link", "del", b}).status.ok()) removed.push_back("bridge " + b);
    }
    for (const auto& s : all.shm) {
        if (!stale(owner_of_name(s))) continue;
        std::error_code ec;
        if (fs::remove(fs::path("/dev/shm") / s, ec)) removed.push_back("shm /dev/shm/" + s);
    }
    return removed;
}

void check_bridge_free(const std::string& bridge) {
    const fs::path dir = fs::path("/sys/class/net") / bridge;
    if (!fs::exists(dir)) return;
    const std::string alias = read_first_line(dir / "ifalias");
    if (auto o = owner_of_alias(alias))
        throw std::runtime_error("--bridge " + bridge + ": in use by the vdc-hil run of pid " + std::to_string(*o) +
                                 "; give another --bridge NAME");
    throw std::runtime_error("--bridge " + bridge +
                             ": a link of that name exists and was not made by vdc-hil; give another --bridge NAME");
}

}  // namespace vdc::hil
