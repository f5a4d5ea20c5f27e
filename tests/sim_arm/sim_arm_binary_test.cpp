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
#include "vdcbus/drivers/plant_effects.hpp"
#include "vdcbus/drivers/shared_segment.hpp"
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

// vdc-sim-arm --plant realistic in lock-step, driven for 100 cycles with constant torques: what
// the clients read, per cycle and joint (position, velocity, reported torque).
std::vector<double> realistic_run(std::uint64_t seed) {
    const std::string shm = "vdc-test-plant-bin-" + std::to_string(::getpid()) + "-" + std::to_string(seed);
    const std::string robot = std::string(VDCBUS_SOURCE_DIR) + "/robots/demo6.yaml";
    std::vector<std::string> args = {VDC_SIM_ARM_BIN, "--robot", robot, "--modules", "2", "--shm", shm, "--clock",
                                     "lockstep", "--command-timeout", "5000", "--plant", "realistic", "--seed",
                                     std::to_string(seed)};
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    Child child;
    std::vector<double> out;
    if (::posix_spawn(&child.pid, VDC_SIM_ARM_BIN, nullptr, nullptr, argv.data(), environ) != 0) return out;
    std::unique_ptr<vdc::drv::SimulatedJoint> j[2];
    for (int i = 0; i < 500 && !j[1]; ++i) {
        try {
            j[0] = std::make_unique<vdc::drv::SimulatedJoint>(shm, 0);
            j[1] = std::make_unique<vdc::drv::SimulatedJoint>(shm, 1);
        } catch (const std::runtime_error&) {
            std::this_thread::sleep_for(10ms);
        }
    }
    if (!j[1]) return out;
    auto seg = vdc::drv::sim::SharedSegment::open(shm);
    for (auto& joint : j) joint->set_lockstep_read_wait(2'000'000'000);
    for (int i = 0; i < 500 && !j[0]->enable(); ++i) std::this_thread::sleep_for(10ms);
    j[1]->enable();
    for (auto& joint : j) joint->set_brake(false);
    vdc::drv::JointReading r;
    for (int c = 0; c < 100; ++c) {
        for (int k = 0; k < 2; ++k) {
            if (!j[k]->read(r)) return {};
            vdc::drv::sim::StateSample st;
            vdc::drv::sim::read_state(seg.segment().slots[k], st);
            out.insert(out.end(), {r.position, r.velocity, st.applied_torque});
        }
        j[0]->command_torque(0.5);
        j[1]->command_torque(-0.25);
    }
    ::kill(child.pid, SIGTERM);
    ::waitpid(child.pid, nullptr, 0);
    child.pid = -1;
    return out;
}

// Same seed, same run to the last bit; another seed, other noise. The clients see whole encoder
// counts and the difference of them as velocity (the encoder of --plant realistic).
TEST(SimArmBinary, RealisticPlantIsReproducibleFromItsSeed) {
    const auto a = realistic_run(5), b = realistic_run(5), c = realistic_run(6);
    ASSERT_EQ(a.size(), 600u);
    EXPECT_EQ(a, b);
    ASSERT_EQ(c.size(), 600u);
    int same_torque = 0;
    for (std::size_t i = 2; i < a.size(); i += 3) same_torque += a[i] == c[i];
    EXPECT_EQ(same_torque, 0);
    const double step = vdc::drv::realistic_plant().encoder_step();
    for (std::size_t i = 0; i < a.size(); i += 3) {
        EXPECT_NEAR(a[i] / step, std::nearbyint(a[i] / step), 1e-6) << i;  // |q| < 1 rad: ~1e-10 counts of rounding
        if (i >= 6) EXPECT_EQ(a[i + 1], (a[i] - a[i - 6]) / 1e-3) << i;      // the same joint's previous cycle
    }
}

TEST(SimArmBinary, BadPlantValuesExitTwoNamingTheOption) {
    const std::string robot = std::string(VDCBUS_SOURCE_DIR) + "/robots/demo6.yaml";
    const auto run = [&](const std::string& extra, std::string& out) {
        out.clear();
        FILE* p = ::popen((std::string(VDC_SIM_ARM_BIN) + " --robot " + robot + " --shm vdc-test-bad-" +
                           std::to_string(::getpid()) + " --duration 0.01 " + extra + " 2>&1")
                              .c_str(),
                          "r");
        char buf[4096];
        while (std::size_t n = std::fread(buf, 1, sizeof buf, p)) out.append(buf, n);
        const int status = ::pclose(p);
        return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    };
    std::string out;
    EXPECT_EQ(run("--ripple 0.9", out), 2);
    EXPECT_NE(out.find("--ripple"), std::string::npos) << out;
    EXPECT_EQ(run("--encoder-edges 3", out), 2);
    EXPECT_NE(out.find("--encoder-edges 3 is not 1, 2 or 4"), std::string::npos) << out;
    EXPECT_EQ(run("--plant stiff", out), 2);
    EXPECT_NE(out.find("--plant"), std::string::npos) << out;
    EXPECT_EQ(run("--plant realistic --substeps 1", out), 2);
    EXPECT_NE(out.find("--substeps 1: the elastic joints' resonance"), std::string::npos) << out;
}

}  // namespace
