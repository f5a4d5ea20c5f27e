// vdc-sim-arm as a process: start it, drive it through SimulatedJoint, query it, stop it
// with SIGTERM, and check what it leaves behind (logs written, /dev/shm entry gone).
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include "vdcbus/drivers/perturbation.hpp"
#include "vdcbus/drivers/simulated_joint.hpp"
#include "vdcbus/robot/robot_file.hpp"

extern char** environ;

namespace {

using namespace std::chrono_literals;
namespace fs = std::filesystem;

std::string slurp(const std::string& path) {
    std::ifstream f(path);
    std::stringstream s;
    s << f.rdbuf();
    return s.str();
}

std::string run_capture(const std::string& cmd) {
    std::string out;
    FILE* p = ::popen(cmd.c_str(), "r");
    if (!p) return out;
    char buf[4096];
    while (std::size_t n = std::fread(buf, 1, sizeof buf, p)) out.append(buf, n);
    ::pclose(p);
    return out;
}

struct Child {
    pid_t pid = -1;
    ~Child() {
        if (pid > 0) {
            ::kill(pid, SIGKILL);
            ::waitpid(pid, nullptr, 0);
        }
    }
};

TEST(SimArmBinary, ServesStopsOnSigtermAndWritesTheTruth) {
    const std::string shm = "vdc-test-bin-" + std::to_string(::getpid());
    const fs::path dir = fs::temp_directory_path() / shm;
    fs::create_directories(dir);
    const std::string json = (dir / "sim.json").string(), csv = (dir / "sim.csv").string();
    const std::string robot = std::string(VDCBUS_SOURCE_DIR) + "/robots/demo6.yaml";
    std::vector<std::string> args = {VDC_SIM_ARM_BIN, "--robot", robot, "--modules", "2", "--shm", shm,
                                     "--clock", "lockstep", "--perturb", "0.2", "--seed", "3",
                                     "--initial-q", "0.1,0.2", "--json", json, "--cycle-log", csv};
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    Child child;
    ASSERT_EQ(::posix_spawn(&child.pid, VDC_SIM_ARM_BIN, nullptr, nullptr, argv.data(), environ), 0);

    std::unique_ptr<vdc::drv::SimulatedJoint> j0, j1;
    for (int i = 0; i < 500 && !j1; ++i) {
        try {
            j0 = std::make_unique<vdc::drv::SimulatedJoint>(shm, 0);
            j1 = std::make_unique<vdc::drv::SimulatedJoint>(shm, 1);
        } catch (const std::runtime_error&) {
            std::this_thread::sleep_for(10ms);
        }
    }
    ASSERT_TRUE(j1) << "vdc-sim-arm did not create /dev/shm/" << shm;
    // Semantics, not timing: the simulator process may be descheduled for a while on 2 shared
    // cores; a read must not give up waiting for the step before it comes.
    j0->set_lockstep_read_wait(2'000'000'000);
    j1->set_lockstep_read_wait(2'000'000'000);
    for (int i = 0; i < 500 && !j0->enable(); ++i) std::this_thread::sleep_for(10ms);
    ASSERT_TRUE(j1->enable());
    j0->set_brake(false);
    j1->set_brake(false);
    vdc::drv::JointReading r;
    for (int c = 0; c < 100; ++c) {
        ASSERT_TRUE(j0->read(r));
        ASSERT_TRUE(j1->read(r));
        ASSERT_EQ(r.sample, static_cast<std::uint64_t>(c + 1));
        j0->command_torque(0.5);
        j1->command_torque(-0.25);
    }
    // Let the last set be applied before anything else happens.
    for (int i = 0; i < 1000 && j0->simulator_cycle() < 100; ++i) std::this_thread::sleep_for(1ms);
    ASSERT_EQ(j0->simulator_cycle(), 100u);

    const std::string q = run_capture(std::string(VDC_SIM_ARM_BIN) + " --query --shm " + shm);
    EXPECT_NE(q.find("\"cycle\": 100"), std::string::npos) << q;
    EXPECT_NE(q.find("\"applied_torque\": -0.25"), std::string::npos) << q;

    ASSERT_EQ(::kill(child.pid, SIGTERM), 0);
    int status = 0;
    ASSERT_EQ(::waitpid(child.pid, &status, 0), child.pid);
    child.pid = -1;
    ASSERT_TRUE(WIFEXITED(status));
    EXPECT_EQ(WEXITSTATUS(status), 0);
    EXPECT_FALSE(fs::exists("/dev/shm/" + shm)) << "segment not unlinked";
    EXPECT_TRUE(j0->faults() & vdc::drv::fault::communication) << "clients see the simulator gone";

    const std::string js = slurp(json);
    EXPECT_NE(js.find("\"cycles\": 100,"), std::string::npos) << js.substr(0, 600);
    // The truth in the JSON is perturb_robot(file, F, seed): reproducible from outside, and the
    // numbers round-trip exactly.
    const auto doc = nlohmann::json::parse(js);
    const auto truth = vdc::drv::perturb_robot(vdc::replicate_module(vdc::load_robot_file(robot), 2), 0.2, 3);
    ASSERT_EQ(doc["true_parameters"].size(), truth.modules.size());
    for (std::size_t k = 0; k < truth.modules.size(); ++k) {
        const auto& m = truth.modules[k];
        const auto& p = doc["true_parameters"][k];
        EXPECT_EQ(p["name"], m.name);
        EXPECT_EQ(p["distal_link"]["mass"].get<double>(), m.distal_link.mass) << m.name;
        EXPECT_EQ(p["drive"]["viscous"].get<double>(), m.drive.viscous) << m.name;
    }
    std::ifstream log(csv);
    std::string header, first;
    std::getline(log, header);
    std::getline(log, first);
    EXPECT_EQ(header, "t,q1,q2,qd1,qd2,tau1,tau2");
    EXPECT_EQ(first, "0,0.10000000000000001,0.20000000000000001,0,0,0.5,-0.25");
    int rows = 1;
    for (std::string line; std::getline(log, line);) ++rows;
    EXPECT_EQ(rows, 100);
    fs::remove_all(dir);
}

TEST(SimArmBinary, BadInputSaysWhatIsWrong) {
    const std::string robot = std::string(VDCBUS_SOURCE_DIR) + "/robots/demo6.yaml";
    const std::string out =
        run_capture(std::string(VDC_SIM_ARM_BIN) + " --robot " + robot + " --initial-q 1,2 --duration 0.01 2>&1");
    EXPECT_NE(out.find("--initial-q has 2 values, the arm has 6 joints"), std::string::npos) << out;
    const std::string nan = run_capture(std::string(VDC_SIM_ARM_BIN) + " --robot " + robot +
                                        " --initial-q 0,nan,0,0,0,0 --duration 0.01 2>&1");
    EXPECT_NE(nan.find("'nan' is not a finite decimal number"), std::string::npos) << nan;
    const std::string q = run_capture(std::string(VDC_SIM_ARM_BIN) + " --query --shm vdc-test-none-" +
                                      std::to_string(::getpid()) + " 2>&1");
    EXPECT_NE(q.find("start vdc-sim-arm"), std::string::npos) << q;
}

}  // namespace
