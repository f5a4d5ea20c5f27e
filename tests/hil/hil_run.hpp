// One vdc-hil run for a test: a child process whose pid the test knows, so the teardown check
// looks for exactly that run's namespaces, links, shared memory and processes.
#pragma once
#include <gtest/gtest.h>
#include <sys/types.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <iostream>
#include <nlohmann/json.hpp>
#include <string>
#include <system_error>
#include <thread>
#include <vector>

#include "debris.hpp"
#include "naming.hpp"
#include "process.hpp"
#include "summary.hpp"

namespace vdc::test {

struct HilRun {
    pid_t pid = -1;
    vdc::hil::ExitStatus status;
    nlohmann::json report;
    std::string output;
    std::string logs;  // the run's --keep-logs directory
};

// `hil_bin --json DIR/report.json --bridge BRIDGE --keep-logs DIR/logs ARGS...` in a fresh DIR
// (output in DIR/output.txt). A run that hangs past 80 s is stopped (SIGTERM: vdc-hil then
// tears down) and fails the test. Afterwards nothing of the run may be left: processes,
// namespaces (the rogue's too), links, the bridge, the arm's shared memory.
inline HilRun run_vdc_hil(const std::string& hil_bin, const std::string& dir, const std::string& bridge,
                          const std::vector<std::string>& args) {
    namespace fs = std::filesystem;
    fs::remove_all(dir);
    fs::create_directories(dir);
    const std::string json_path = dir + "/report.json";
    std::vector<std::string> argv{hil_bin, "--json", json_path, "--bridge", bridge, "--keep-logs", dir + "/logs"};
    argv.insert(argv.end(), args.begin(), args.end());
    vdc::hil::Child child("vdc-hil", argv, dir + "/output.txt");
    child.start();
    HilRun r;
    r.pid = child.pid();
    r.logs = dir + "/logs";
    const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(80);
    while (!child.poll() && std::chrono::steady_clock::now() < until)
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
    EXPECT_TRUE(child.poll().has_value()) << "vdc-hil did not finish within 80 s";
    r.status = child.stop(std::chrono::milliseconds(30'000));
    r.report = vdc::hil::read_json_file(json_path);
    r.output = child.log_tail(60);
    // Clean teardown, checked independently of the report's own "teardown" field.
    const vdc::hil::Leftovers left = vdc::hil::scan_leftovers(r.pid);
    EXPECT_TRUE(left.empty()) << "run " << r.pid << " left: " << left.describe();
    EXPECT_FALSE(fs::exists("/sys/class/net/" + bridge)) << "bridge " << bridge << " left behind";
    EXPECT_FALSE(fs::exists("/dev/shm/" + vdc::hil::shm_name(r.pid)));
    std::error_code ec;
    for (const auto& e : fs::directory_iterator("/run/netns", ec))
        EXPECT_NE(e.path().filename().string().rfind(vdc::hil::run_prefix(r.pid) + "-", 0), 0u) << e.path();
    return r;
}

// The run directories of the test now running (HilTest removes them after it).
inline std::vector<std::string>& test_run_dirs() {
    static std::vector<std::string> dirs;
    return dirs;
}

// The fixture of a file of HIL tests: root is required (the test fails without it: CI runs as
// root), and each test's run directories (test_run_dirs) are removed afterwards unless it
// failed, when they are kept and named for the post-mortem.
class HilTest : public ::testing::Test {
protected:
    void SetUp() override {
        if (::geteuid() != 0) GTEST_FAIL() << "hil tests need root (network namespaces, veth, bridge); run as root";
    }
    void TearDown() override {
        for (const auto& d : test_run_dirs()) {
            if (HasFailure())
                std::cout << "logs of the failed run kept in " << d << "\n";
            else
                std::filesystem::remove_all(d);
        }
        test_run_dirs().clear();
    }
    // vdc-hil with `base` then `args` in a fresh directory named after `file_tag`, this process
    // and `run_tag`, on its own bridge `bridge_prefix` + pid (kept within IFNAMSIZ).
    HilRun run(const std::string& hil_bin, const std::string& file_tag, const std::string& bridge_prefix,
               const std::string& run_tag, std::vector<std::string> base, const std::vector<std::string>& args) {
        const std::string dir = (std::filesystem::temp_directory_path() /
                                 (file_tag + "-" + std::to_string(::getpid()) + "-" + run_tag))
                                    .string();
        test_run_dirs().push_back(dir);
        base.insert(base.end(), args.begin(), args.end());
        return run_vdc_hil(hil_bin, dir, bridge_prefix + std::to_string(::getpid() % 1000000), base);
    }
};

}  // namespace vdc::test
