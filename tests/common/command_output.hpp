// A program run through the shell for a command-line test: its exit status (-1 if it did not
// exit) and everything it printed (stdout and stderr, in order).
#pragma once
#include <sys/wait.h>

#include <cstdio>
#include <string>
#include <utility>

namespace vdc::test {

inline std::pair<int, std::string> command_output(const std::string& command) {
    std::string out;
    FILE* f = popen((command + " 2>&1").c_str(), "r");
    if (f == nullptr) return {-1, "popen failed"};
    char buf[1024];
    while (std::fgets(buf, sizeof buf, f)) out += buf;
    const int st = pclose(f);
    return {WIFEXITED(st) ? WEXITSTATUS(st) : -1, out};
}

}  // namespace vdc::test
