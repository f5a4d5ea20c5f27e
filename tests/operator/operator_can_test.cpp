// vdc-scan and vdc-ctl on CAN (label can; on vcan natively, else inside User-Mode Linux:
// tools/uml/run-can-tests.sh): the real vdc-moduled with a plugin joint as node 2, on CAN FD
// and on classic CAN. vdc-scan finds it at its node id with its serial, state and DIAGNOSTICS,
// and with -v reads its descriptor through the segmentation (docs/protocol.md §6.4) whole: its
// BLAKE2b-256 is the hash the module announced. vdc-ctl diag answers (exit 0); enable of a
// never-configured module is refused before anything is sent (exit 1).
#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>

#include "command_output.hpp"
#include "descriptor_hash.hpp"
#include "daemon_process.hpp"

namespace {

std::string env_or(const char* name, const char* fallback) {
    const char* v = std::getenv(name);
    return v && *v ? v : fallback;
}


void scan_one_module(const std::string& interface) {
    vdc::test::Daemon d({VDC_MODULED_BIN, "--bus", "can:" + interface, "--node-id", "2", "--robot",
                         std::string(VDCBUS_SOURCE_DIR) + "/robots/demo6.yaml", "--module", "2", "--serial",
                         "SN-CAN-2", "--joint",
                         "plugin:libvdc_joint_example.so:inertia=0.01,stiffness=0,damping=0,dt=0.001", "--controller",
                         "torque", "--priority", "0"});
    ASSERT_GT(d.pid, 0);
    const std::string json = "/tmp/vdc-op-can-" + std::to_string(::getpid()) + "-" + interface + ".json";
    int rc = 1;
    std::string out;
    for (int i = 0; i < 30 && rc != 0; ++i) {  // while the daemon starts
        std::tie(rc, out) = vdc::test::command_output(std::string(VDC_SCAN_BIN) + " --bus can:" + interface +
                                                      " -v --expect 1 --json " + json);
        if (rc != 0) std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    ASSERT_EQ(rc, 0) << out;
    std::ifstream in(json);
    ASSERT_TRUE(in) << json;
    const auto j = nlohmann::json::parse(in);
    ASSERT_EQ(j["modules"].size(), 1u);
    const auto& m = j["modules"][0];
    EXPECT_EQ(m["address"], 2);  // on CAN the node id, from power-on
    EXPECT_EQ(m["name"], "m2");
    EXPECT_EQ(m["serial"], "SN-CAN-2");
    EXPECT_EQ(m["diagnostics"]["state"], "unconfigured");
    EXPECT_EQ(m["diagnostics"]["faults"], "none");
    EXPECT_EQ(m["diagnostics"]["watchdog_periods"], 50);
    ASSERT_TRUE(m.contains("descriptor"));
    const std::string text = m["descriptor"];
    EXPECT_EQ(text.size(), m["descriptor_length"].get<std::size_t>());
    EXPECT_EQ(vdc::test::blake2b_256_hex(text), m["descriptor_hash"]);

    std::tie(rc, out) = vdc::test::command_output(std::string(VDC_CTL_BIN) + " --bus can:" + interface +
                                                  " --module m2 diag");
    EXPECT_EQ(rc, 0) << out;
    EXPECT_NE(out.find("unconfigured, faults none"), std::string::npos) << out;
    std::tie(rc, out) = vdc::test::command_output(std::string(VDC_CTL_BIN) + " --bus can:" + interface +
                                                  " --module 2 enable");
    EXPECT_EQ(rc, 1) << out;
    EXPECT_NE(out.find("never been configured"), std::string::npos) << out;
    EXPECT_EQ(d.stop(), 0);
    std::remove(json.c_str());
}

}  // namespace

TEST(OperatorCan, ScanAndDiagOnCanFd) { scan_one_module(env_or("VDC_CAN_FD_IF", "vcan0")); }
TEST(OperatorCan, ScanAndDiagOnClassicCan) { scan_one_module(env_or("VDC_CAN_CLASSIC_IF", "vcan1")); }
