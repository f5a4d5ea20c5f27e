// Test scaffolding for the veth/bridge tests: named network namespaces created with iproute2,
// removed by RAII (deleting a namespace deletes the veth ends and the bridge inside it), and a
// way to run code inside one: a helper thread setns()es to the namespace, runs the function
// (e.g. opens a socket, which stays in that namespace for its life) and returns the result to
// the gtest thread, which then drives every end itself.
#pragma once
#include <fcntl.h>
#include <sched.h>
#include <signal.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <exception>
#include <optional>
#include <type_traits>
#include <cstdlib>
#include <functional>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

namespace vdc::test {

inline const std::string kNsPrefix = "vdc-test-";

inline int sh(const std::string& cmd) {
    const int rc = std::system((cmd + " >/dev/null 2>&1").c_str());
    return rc;
}
inline void must(const std::string& cmd) {
    if (sh(cmd) != 0) throw std::runtime_error("command failed: " + cmd);
}

// Remove namespaces left by earlier runs that died (their pid is gone).
inline void remove_stale_namespaces() {
    FILE* p = popen("ip netns list 2>/dev/null", "r");
    if (!p) return;
    char line[256];
    std::vector<std::string> stale;
    while (fgets(line, sizeof line, p)) {
        std::string name(line);
        name = name.substr(0, name.find_first_of(" \n"));
        if (name.rfind(kNsPrefix, 0) != 0) continue;
        // Only names of our own form, vdc-test-<pid>-<tag>: others using the prefix are not ours.
        char* end = nullptr;
        const long pid = std::strtol(name.c_str() + kNsPrefix.size(), &end, 10);
        if (pid <= 0 || !end || *end != '-') continue;
        if (kill(static_cast<pid_t>(pid), 0) != 0 && errno == ESRCH) stale.push_back(name);
    }
    pclose(p);
    for (auto& n : stale) sh("ip netns del " + n);
}

class NetNs {
public:
    explicit NetNs(const std::string& tag) : name_(kNsPrefix + std::to_string(getpid()) + "-" + tag) {
        sh("ip netns del " + name_);
        must("ip netns add " + name_);
        fd_ = ::open(("/var/run/netns/" + name_).c_str(), O_RDONLY | O_CLOEXEC);
        if (fd_ < 0) throw std::runtime_error("cannot open /var/run/netns/" + name_);
        must("ip -n " + name_ + " link set lo up");
    }
    ~NetNs() {
        if (fd_ >= 0) ::close(fd_);
        sh("ip netns del " + name_);
    }
    NetNs(const NetNs&) = delete;
    NetNs& operator=(const NetNs&) = delete;
    const std::string& name() const { return name_; }
    int fd() const { return fd_; }
    void run(const std::string& ip_args) const { must("ip -n " + name_ + " " + ip_args); }

    // Run f inside this namespace (on a helper thread) and return its result.
    template <class F>
    auto in(F&& f) const -> decltype(f()) {
        using R = decltype(f());
        std::exception_ptr err;
        if constexpr (std::is_void_v<R>) {
            std::thread t([&] {
                try {
                    enter();
                    f();
                } catch (...) {
                    err = std::current_exception();
                }
            });
            t.join();
            if (err) std::rethrow_exception(err);
        } else {
            std::optional<R> out;
            std::thread t([&] {
                try {
                    enter();
                    out.emplace(f());
                } catch (...) {
                    err = std::current_exception();
                }
            });
            t.join();
            if (err) std::rethrow_exception(err);
            return std::move(*out);
        }
    }

private:
    void enter() const {
        if (setns(fd_, CLONE_NEWNET) != 0) throw std::runtime_error("setns to " + name_ + " failed");
    }
    std::string name_;
    int fd_ = -1;
};

// veth pair: end `a_if` in namespace a, end `b_if` in namespace b, both up, fixed MACs.
inline void add_veth(const NetNs& a, const std::string& a_if, const std::string& a_mac, const NetNs& b,
                     const std::string& b_if, const std::string& b_mac) {
    must("ip link add " + a_if + " netns " + a.name() + " address " + a_mac + " type veth peer name " + b_if +
         " netns " + b.name() + " address " + b_mac);
    a.run("link set " + a_if + " up");
    b.run("link set " + b_if + " up");
}

}  // namespace vdc::test
