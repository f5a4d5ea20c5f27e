// vdc-moduled's --joint: a bad URI or plugin arguments exit 2 with the URI, the problem and
// the allowed forms; a simulator segment that is not there exits 1; --help lists the forms.
// The joint is opened before the bus interface, so none of this needs privileges.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "vdcbus/drivers/joint_factory.hpp"

extern char** environ;

namespace {

struct Outcome {
    int status = -1;
    std::string out;  // stdout and stderr
};

Outcome moduled(std::vector<std::string> args) {
    const std::string log = "/tmp/vdc-moduled-joint-" + std::to_string(::getpid()) + ".txt";
    args.insert(args.begin(), VDC_MODULED_BIN);
    std::vector<char*> argv;
    for (auto& s : args) argv.push_back(s.data());
    argv.push_back(nullptr);
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_addopen(&fa, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_adddup2(&fa, 1, 2);
    pid_t pid = -1;
    Outcome r;
    if (posix_spawn(&pid, argv[0], &fa, nullptr, argv.data(), environ) == 0) {
        int st = 0;
        ::waitpid(pid, &st, 0);
        r.status = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
    }
    posix_spawn_file_actions_destroy(&fa);
    std::ifstream in(log);
    std::ostringstream text;
    text << in.rdbuf();
    r.out = text.str();
    ::unlink(log.c_str());
    return r;
}

Outcome with_joint(const std::string& uri) {
    return moduled({"--interface", "vdc-no-such-if", "--robot", std::string(VDCBUS_SOURCE_DIR) + "/robots/demo6.yaml",
                    "--module", "1", "--priority", "0", "--joint", uri});
}

const std::string kForms = "(allowed: sim:SHM_NAME, plugin:PATH.so[:ARGS], cia402:IFACE:NODE_ID)";

TEST(ModuledJointUri, UnknownSchemeExits2WithTheForms) {
    const Outcome r = with_joint("ethercat:eth1:3");
    EXPECT_EQ(r.status, 2) << r.out;
    EXPECT_NE(r.out.find("error: module m1: joint 'ethercat:eth1:3': unknown scheme 'ethercat' " + kForms),
              std::string::npos)
        << r.out;
    const Outcome bare = with_joint("arm0");
    EXPECT_EQ(bare.status, 2) << bare.out;
    EXPECT_NE(bare.out.find("joint 'arm0': no scheme"), std::string::npos) << bare.out;
}

TEST(ModuledJointUri, BadPluginArgumentsExit2) {
    const std::string uri = std::string("plugin:") + VDC_JOINT_EXAMPLE_PLUGIN + ":inertia=0.01,stiffnes=2";
    const Outcome r = with_joint(uri);
    EXPECT_EQ(r.status, 2) << r.out;
    EXPECT_NE(r.out.find("joint '" + uri + "': plugin " + VDC_JOINT_EXAMPLE_PLUGIN +
                         ": arguments 'inertia=0.01,stiffnes=2' refused: unknown key 'stiffnes' (allowed: inertia, "
                         "stiffness, damping, dt, q0, torque_limit, travel)"),
              std::string::npos)
        << r.out;
    const Outcome missing = with_joint("plugin:/nonexistent/libdrive.so");
    EXPECT_EQ(missing.status, 2) << missing.out;
    EXPECT_NE(missing.out.find("cannot open shared object file"), std::string::npos) << missing.out;
}

TEST(ModuledJointUri, ThePluginIsFoundByItsBareName) {
    // The daemon's RUNPATH ($ORIGIN/../lib) holds the example plugin: its arguments are checked,
    // so it was loaded.
    const Outcome r = with_joint("plugin:libvdc_joint_example.so:dt=0");
    EXPECT_EQ(r.status, 2) << r.out;
    EXPECT_NE(r.out.find("refused: dt: 0 is out of range"), std::string::npos) << r.out;
}

TEST(ModuledJointUri, MissingSimulatorExits1) {
    const Outcome r = with_joint("sim:vdc-no-such-segment");
    EXPECT_EQ(r.status, 1) << r.out;
    EXPECT_NE(r.out.find("module m1: joint 'sim:vdc-no-such-segment': no simulator segment"), std::string::npos)
        << r.out;
}

TEST(ModuledJointUri, OneUriPerModuleOrOneForAll) {
    const Outcome r = moduled({"--interface", "vdc-no-such-if", "--robot",
                           std::string(VDCBUS_SOURCE_DIR) + "/robots/demo6.yaml", "--module", "1-3", "--joint",
                           "sim:a", "--joint", "sim:b"});
    EXPECT_EQ(r.status, 2) << r.out;
    EXPECT_NE(r.out.find("--joint: given 2 times for 3 modules"), std::string::npos) << r.out;
}

TEST(ModuledJointUri, HelpListsTheForms) {
    const Outcome r = moduled({"--help"});
    EXPECT_EQ(r.status, 0);
    for (const char* form : {"sim:SHM_NAME", "plugin:PATH.so[:ARGS]", "cia402:IFACE:NODE_ID"})
        EXPECT_NE(r.out.find(form), std::string::npos) << form << "\n" << r.out;
}

}  // namespace
