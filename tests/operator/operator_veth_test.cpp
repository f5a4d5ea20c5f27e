// vdc-scan and vdc-ctl against the real vdc-moduled on a veth pair (label veth, needs root).
// The test's end of the pair plays the master: it configures and enables the module, cycles it
// for a while, then goes silent, so the module's watchdog puts it in fault. The tools then run on
// that same interface (the station that configured the module): vdc-scan lists the module with
// its serial, state, fault and descriptor; vdc-ctl diag reads its counters; vdc-ctl reset brings
// it back to configured, as the module's own DIAGNOSTICS confirm.
#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>

#include "command_output.hpp"
#include "descriptor_hash.hpp"
#include "cycle_driver.hpp"
#include "daemon_process.hpp"
#include "vdcbus/drivers/eth_transport.hpp"
#include "vdcbus/protocol/management.hpp"

using namespace vdc;
namespace p = vdc::proto;

namespace {

nlohmann::json read_json(const std::string& path) {
    std::ifstream in(path);
    if (!in) return {};
    return nlohmann::json::parse(in, nullptr, false);
}


}  // namespace

TEST(OperatorVeth, ScanListsAFaultedModuleAndCtlResetBringsItBack) {
    if (::geteuid() != 0) GTEST_FAIL() << "needs root (veth pair, AF_PACKET)";
    test::VethPair veth("vdcop");
    ASSERT_TRUE(veth.ok) << "cannot create veth pair " << veth.a << "/" << veth.b;
    const std::string tmp = "/tmp/vdc-operator-" + std::to_string(::getpid());
    // The shipped watchdog (50 periods) and a plugin joint: no simulator needed.
    test::Daemon d({VDC_MODULED_BIN, "--interface", veth.a, "--robot",
                    std::string(VDCBUS_SOURCE_DIR) + "/robots/demo6.yaml", "--module", "2", "--serial", "SN-OP-0002",
                    "--joint", "plugin:libvdc_joint_example.so:inertia=0.01,stiffness=0,damping=0,dt=0.001",
                    "--controller", "torque", "--priority", "0"});
    ASSERT_GT(d.pid, 0);
    drv::EthConfig ec;
    ec.interface = veth.b;
    ec.group = p::ProtocolConfig{}.group_mac;
    test::Bus bus(ec);
    const drv::MacAddress group = *ec.group;
    const std::string us = drv::to_string(bus.eth.local_address().mac);

    // Before anything: vdc-scan finds it unconfigured, with no session and no owner.
    drv::Address module{};
    std::span<const std::uint8_t> reply;
    for (int i = 0; i < 50 && reply.empty(); ++i) {  // while the daemon starts up
        bus.send(group, p::encode_discovery_request(bus.tx, {0, 0, 1, {}}, p::Profile::full32));
        reply = bus.wait_for(p::MsgType::discovery_reply, 100, &module);
    }
    ASSERT_FALSE(reply.empty()) << "no DISCOVERY_REPLY from vdc-moduled";
    auto [rc, out] = test::command_output(std::string(VDC_SCAN_BIN) + " --bus eth:" + veth.b + " --json " + tmp +
                                          "-scan0.json --expect 1");
    ASSERT_EQ(rc, 0) << out;
    auto scan = read_json(tmp + "-scan0.json");
    ASSERT_EQ(scan["modules"].size(), 1u) << scan.dump(2);
    EXPECT_EQ(scan["modules"][0]["name"], "m2");
    EXPECT_EQ(scan["modules"][0]["serial"], "SN-OP-0002");
    EXPECT_EQ(scan["modules"][0]["station"], drv::to_string(module.mac));
    EXPECT_EQ(scan["modules"][0]["diagnostics"]["state"], "unconfigured");
    EXPECT_EQ(scan["modules"][0]["diagnostics"]["session"], 0);
    EXPECT_EQ(scan["modules"][0]["diagnostics"]["owner"], "-");
    EXPECT_EQ(scan["master_cycling"], false);

    // This station configures and enables it and drives it at 1 kHz for 0.3 s, then is silent.
    const std::uint16_t session = 0x4747;
    p::Configure c;
    c.address = 2;
    c.profile = p::Profile::full32;
    c.session = session;
    c.cycle_rate_hz = 1000;
    bus.send(module.mac, p::encode_configure(bus.tx, {0, 0, 1, {}}, p::Profile::full32, 0, c));
    ASSERT_FALSE(bus.wait_for(p::MsgType::status_report, 1000).empty());
    bus.send(group, p::encode_state_command(bus.tx, {0, session, 1, {}}, p::Profile::full32, 2,
                                           p::StateCommandCode::enable));
    reply = bus.wait_for(p::MsgType::status_report, 1000);
    ASSERT_FALSE(reply.empty());
    ASSERT_EQ(p::decode_status_report(reply).value.body.state, p::ModuleState::enabled);
    {
        test::CycleDriver master(ec, session, 2, {CommD{0.0}}, 1);
        std::this_thread::sleep_for(std::chrono::milliseconds(300));
        master.stop();
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(200));  // 4 × the 50 ms watchdog

    // vdc-scan -v: the fault by name, the owner (us), the counters and the descriptor, whose
    // BLAKE2b-256 is the hash the module announced.
    std::tie(rc, out) = test::command_output(std::string(VDC_SCAN_BIN) + " --bus eth:" + veth.b + " -v --json " +
                                             tmp + "-scan1.json");
    ASSERT_EQ(rc, 0) << out;
    scan = read_json(tmp + "-scan1.json");
    ASSERT_EQ(scan["modules"].size(), 1u);
    const auto& m = scan["modules"][0];
    EXPECT_EQ(m["address"], 2);
    EXPECT_EQ(m["state"], "fault");
    EXPECT_EQ(m["diagnostics"]["state"], "fault");
    EXPECT_EQ(m["diagnostics"]["faults"], "cycle_watchdog");
    EXPECT_EQ(m["diagnostics"]["session"], session);
    EXPECT_EQ(m["diagnostics"]["owned"], false);  // the watchdog ended the session
    EXPECT_EQ(m["diagnostics"]["owner"], us);
    EXPECT_EQ(m["diagnostics"]["watchdog_periods"], 50);
    EXPECT_EQ(m["diagnostics"]["counters"]["watchdog_trips"], 1);
    // 0.3 s at 1 kHz: the driver's cycles, each answered (a few may be lost on a loaded machine).
    EXPECT_GT(m["diagnostics"]["counters"]["a_replies"].get<int>(), 200);
    // One torque per answered cycle, but for a lost A request or D (counted apart by the module).
    EXPECT_NEAR(m["diagnostics"]["counters"]["torques_applied"].get<double>(),
                m["diagnostics"]["counters"]["a_replies"].get<double>(), 15.0);
    ASSERT_TRUE(m.contains("descriptor"));
    const std::string text = m["descriptor"];
    EXPECT_EQ(text.size(), m["descriptor_length"].get<std::size_t>());
    EXPECT_EQ(vdc::test::blake2b_256_hex(text), m["descriptor_hash"]);
    EXPECT_NE(text.find("m2"), std::string::npos);

    // vdc-ctl diag: exit 0, the same fault in words.
    std::tie(rc, out) = test::command_output(std::string(VDC_CTL_BIN) + " --bus eth:" + veth.b + " --module m2 diag");
    EXPECT_EQ(rc, 0) << out;
    EXPECT_NE(out.find("fault, faults cycle_watchdog"), std::string::npos) << out;
    // A module that is not there: exit 1, said.
    std::tie(rc, out) = test::command_output(std::string(VDC_CTL_BIN) + " --bus eth:" + veth.b + " --module m7 reset");
    EXPECT_EQ(rc, 1) << out;
    EXPECT_NE(out.find("no module 'm7'"), std::string::npos) << out;
    // ENABLE of a faulted module: the module itself refuses it (not allowed in fault): exit 1.
    std::tie(rc, out) = test::command_output(std::string(VDC_CTL_BIN) + " --bus eth:" + veth.b + " --module m2 enable");
    EXPECT_EQ(rc, 1) << out;
    EXPECT_NE(out.find("rejected"), std::string::npos) << out;
    // vdc-ctl reset (by address): accepted, back to configured, the fault cleared.
    std::tie(rc, out) = test::command_output(std::string(VDC_CTL_BIN) + " --bus eth:" + veth.b +
                                             " --module 2 reset --json " + tmp + "-reset.json");
    EXPECT_EQ(rc, 0) << out;
    const auto reset = read_json(tmp + "-reset.json");
    ASSERT_EQ(reset["modules"].size(), 1u) << reset.dump(2);
    EXPECT_EQ(reset["modules"][0]["ok"], true);
    EXPECT_EQ(reset["modules"][0]["result"], "accepted");
    EXPECT_EQ(reset["modules"][0]["before"]["state"], "fault");
    EXPECT_EQ(reset["modules"][0]["after"]["state"], "configured");
    EXPECT_EQ(reset["modules"][0]["after"]["fault_bits"], 0);
    EXPECT_EQ(reset["modules"][0]["after"]["session"], session);
    EXPECT_EQ(d.stop(), 0);
    for (const char* f : {"-scan0.json", "-scan1.json", "-reset.json"}) std::remove((tmp + f).c_str());
}

// Usage errors exit 2 and name the option (the project's command-line habit).
TEST(OperatorVeth, UsageErrorsExit2) {
    auto [rc, out] = test::command_output(std::string(VDC_CTL_BIN) + " reset");
    EXPECT_EQ(rc, 2) << out;
    EXPECT_NE(out.find("--bus and --module"), std::string::npos) << out;
    std::tie(rc, out) = test::command_output(std::string(VDC_CTL_BIN) + " --bus eth:x --module m1 jump");
    EXPECT_EQ(rc, 2) << out;
    std::tie(rc, out) = test::command_output(std::string(VDC_SCAN_BIN) + " --bus usb:x");
    EXPECT_EQ(rc, 2) << out;
    EXPECT_NE(out.find("--bus 'usb:x'"), std::string::npos) << out;
}
