// Programs a capture test runs beside the one it tests: started in the background with their
// output in a file, waited for with a timeout, ended whatever the test does (Cleanup), and the
// interface they capture on waited for.
#pragma once
#include <fcntl.h>
#include <net/if.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

namespace vdc::dumptest {

inline pid_t spawn_bg(const std::vector<std::string>& argv, const std::string& log) {
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_addopen(&fa, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_adddup2(&fa, 1, 2);
    std::vector<char*> args;
    for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    pid_t pid = -1;
    if (posix_spawnp(&pid, args[0], &fa, nullptr, args.data(), environ) != 0) pid = -1;
    posix_spawn_file_actions_destroy(&fa);
    return pid;
}

// Waits up to `timeout` for pid; true if it exited (status in *st).
inline bool wait_for(pid_t pid, std::chrono::milliseconds timeout, int* st) {
    const auto end = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < end) {
        if (::waitpid(pid, st, WNOHANG) == pid) return true;
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    return false;
}

// The interface exists and is administratively up (/sys/class/net/IF/flags has IFF_UP).
inline bool link_up(const std::string& name) {
    std::ifstream f("/sys/class/net/" + name + "/flags");
    unsigned long flags = 0;
    return f >> std::hex >> flags && (flags & IFF_UP) != 0;
}

// Whatever happens in the test, the child processes end and the temp dir goes.
struct Cleanup {
    std::vector<pid_t> pids;
    std::filesystem::path dir;
    ~Cleanup() {
        for (pid_t p : pids) {
            int st = 0;
            if (p > 0 && ::waitpid(p, &st, WNOHANG) == 0) {
                ::kill(p, SIGTERM);  // vdc-hil tears its namespaces and bridge down on SIGTERM
                if (!wait_for(p, std::chrono::seconds(30), &st)) {
                    ::kill(p, SIGKILL);
                    ::waitpid(p, &st, 0);
                }
            }
        }
        if (!dir.empty()) std::filesystem::remove_all(dir);
    }
};

}  // namespace vdc::dumptest
