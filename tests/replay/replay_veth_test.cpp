// vdc-replay against a real module daemon (label veth, root; fails without it): a short run of
// vdc-master (--controller pid) and vdc-moduled (--controller torque, the example plugin joint),
// each on a veth pair bridged to the other, is captured on the bridge with vdc-dump -w; the
// capture is then replayed with --timed onto a fresh vdc-moduled on another veth pair, and that
// daemon must apply the same torques.
// 100 Hz and SCHED_FIFO (kPriority): a D that waited in the daemon's queue for more than a period
// is dropped or applied late by the daemon's own timing (d_too_old, d_late_applied), which a
// replay cannot reproduce; 10 ms periods and real-time priorities keep the stalls of this
// shared machine from causing one (at 250 Hz a run in four had one).
//
// Why the comparison is exact: in torque mode the daemon commands D's value as the joint
// torque, and the plugin joint advances its model by a fixed dt per torque command, so the
// joint's state is a function of the sequence of torques applied, not of time. The replayed D
// frames are the recorded bytes, so if every one is applied, in order, the fresh joint goes
// through bit-for-bit the same states: every A reply of the replay (captured too) carries the
// same position and velocity as the recorded one of its cycle, and both daemons end with the
// same last torque, position, velocity and counters.
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <thread>

#include "daemon_process.hpp"
#include "run_tool.hpp"

namespace fs = std::filesystem;
using nlohmann::json;
using vdc::dumptest::json_lines;
using vdc::dumptest::RunResult;
using vdc::dumptest::run_tool;
using vdc::dumptest::slurp;
using vdc::test::Daemon;
using vdc::test::VethPair;

namespace {

const std::string kRobot = std::string(VDCBUS_SOURCE_DIR) + "/tests/replay/replay1.yaml";
// J = 0.08 kg·m² and 0.8 N·m·s/rad (near the robot file's reflected rotor inertia and viscous
// friction), one 10 ms step per torque command as the 100 Hz master runs; with Kp 20 N·m/rad and
// Kd 1 N·m·s/rad (ω_n 16 rad/s, ζ 0.7, Kd·dt/J 0.125) the PID follows its small sine, well
// inside the velocity limit.
const std::string kJoint = "plugin:libvdc_joint_example.so:inertia=0.08,stiffness=0,damping=0.8,dt=0.01";

// SCHED_FIFO for the master, both daemons and the replay: time-shared, any of them can stall
// for milliseconds behind a build on this machine, and a D that reaches the daemon more than a
// period after its A request is dropped or applied late (d_too_old, d_late_applied) in one run
// and not in the other.
const char* const kPriority = "40";

Daemon start_moduled(const std::string& iface, const std::string& json_file, const std::string& log) {
    return Daemon({VDC_MODULED_BIN, "--interface", iface, "--robot", kRobot, "--module", "1", "--joint", kJoint,
                   "--controller", "torque", "--priority", kPriority, "--json", json_file},
                  log);
}

// vdc-dump capturing `iface` into `pcap` (quiet: --summary, written at the end to `summary`).
Daemon start_capture(const std::string& iface, const std::string& pcap, const std::string& summary,
                     const std::string& log) {
    Daemon d({VDC_DUMP_BIN, "-i", iface, "-w", pcap, "--summary", "--json", summary}, log);
    std::this_thread::sleep_for(std::chrono::milliseconds(300));  // the capture is open
    return d;
}

// A Linux bridge over `ports`, all without IPv6 (no router solicitations in the capture).
struct Bridge {
    std::string name;
    bool ok = false;
    Bridge(std::string n, const std::vector<std::string>& ports) : name(std::move(n)) {
        std::system(("ip link del " + name + " 2>/dev/null").c_str());  // debris of an earlier run
        std::string cmd = "ip link add name " + name + " type bridge && sysctl -qw net.ipv6.conf." + name +
                          ".disable_ipv6=1";
        for (const std::string& port : ports)
            cmd += " && sysctl -qw net.ipv6.conf." + port + ".disable_ipv6=1 && ip link set " + port + " master " + name;
        ok = std::system((cmd + " && ip link set " + name + " up").c_str()) == 0;
    }
    ~Bridge() { std::system(("ip link del " + name + " 2>/dev/null").c_str()); }
};

json read_json(const std::string& path) {
    std::ifstream in(path);
    if (!in) throw std::runtime_error(path + ": missing");
    return json::parse(in);
}

// Per cycle, the A reply's joint position and velocity (exact, as decoded from the wire).
std::map<std::uint32_t, std::pair<double, double>> a_replies(const std::string& pcap) {
    const RunResult r = run_tool({VDC_DUMP_BIN, "-r", pcap, "--json"});
    EXPECT_EQ(r.exit_code, 0) << r.err;
    std::map<std::uint32_t, std::pair<double, double>> out;
    for (const json& f : json_lines(r.out)) {
        if (f.value("type", json()) != "A_REPLY" || f["crc_ok"] != true) continue;
        const json& p = f["packages"][0];
        out[f["cycle"].get<std::uint32_t>()] = {p["joint_position_rad"].get<double>(),
                                                p.value("joint_velocity_rad_s", 0.0)};
    }
    return out;
}

bool master_type(const std::string& type) {
    return type == "A_REQUEST" || type == "B" || type == "D" || type == "DISCOVERY_REQUEST" ||
           type == "DESCRIPTOR_READ_REQUEST" || type == "CONFIGURE" || type == "STATE_COMMAND";
}

// Frames of the capture by type name, and the time from its first master frame to its last.
struct Recorded {
    std::map<std::string, long> types;
    double master_span_s = 0;
};
Recorded recorded_in(const std::string& pcap) {
    const RunResult r = run_tool({VDC_DUMP_BIN, "-r", pcap, "--json"});
    EXPECT_EQ(r.exit_code, 0) << r.err;
    Recorded out;
    double first = -1, last = -1;
    for (const json& f : json_lines(r.out)) {
        if (!f.contains("type") || !f["type"].is_string()) continue;
        const std::string type = f["type"].get<std::string>();
        ++out.types[type];
        if (!master_type(type)) continue;
        const double ts = std::stod(f["ts"].get<std::string>());
        if (first < 0) first = ts;
        last = ts;
    }
    out.master_span_s = last - first;
    return out;
}

}  // namespace

TEST(ReplayVeth, AReplayedMasterMakesAFreshDaemonApplyTheSameTorques) {
    ASSERT_EQ(::geteuid(), 0) << "needs root (veth pairs, AF_PACKET, live capture)";
    const fs::path dir = fs::temp_directory_path() / ("vdc_replay_veth_" + std::to_string(::getpid()));
    fs::create_directories(dir);
    const auto p = [&](const char* name) { return (dir / name).string(); };

    // 1. The original run: master and daemon each on a veth pair whose other ends are bridged,
    // captured on the bridge. (A capture on either station's own interface misses that
    // station's frames: the transport sends with PACKET_QDISC_BYPASS, which packet taps on the
    // sending interface do not see.)
    std::string module_mac;
    {
        VethPair m("rp", "m"), d("rp", "d");
        ASSERT_TRUE(m.ok && d.ok) << "cannot create the veth pairs " << m.a << ", " << d.a;
        Bridge br("rp" + std::to_string(::getpid() % 100000) + "br", {m.b, d.b});
        ASSERT_TRUE(br.ok) << "cannot create the bridge " << br.name;
        Daemon moduled = start_moduled(d.a, p("orig_module.json"), p("orig_module.log"));
        ASSERT_GT(moduled.pid, 0);
        Daemon capture = start_capture(br.name, p("orig.pcap"), p("orig_summary.json"), p("orig_dump.log"));
        ASSERT_GT(capture.pid, 0);
        const RunResult master = run_tool({VDC_MASTER_BIN, "--interface", m.a, "--robot", kRobot, "--rate", "100",
                                           "--duration", "1", "--controller", "pid", "--pid-kp", "20", "--pid-ki", "0",
                                           "--pid-kd", "1", "--trajectory", "sine",
                                           "--sine-amplitude", "0.05", "--sine-frequency", "2", "--sine-ramp", "0.1",
                                           "--priority", kPriority, "--no-console-statistics", "--json", p("master.json")});
        ASSERT_EQ(master.exit_code, 0) << master.out << master.err;
        // The master disabled the module at its end: nothing changes any more.
        std::this_thread::sleep_for(std::chrono::milliseconds(100));
        EXPECT_EQ(capture.stop(), 0) << slurp(p("orig_dump.log"));
        EXPECT_EQ(moduled.stop(), 0) << slurp(p("orig_module.log"));
        module_mac = read_json(p("orig_module.json"))["station"].get<std::string>();
    }
    const json orig = read_json(p("orig_module.json"));
    const long torques = orig["counters"]["torque_commands"].get<long>();
    ASSERT_GT(torques, 80) << "the original run applied few torques: " << orig.dump(2);
    ASSERT_NE(orig["joint"]["position"].get<double>(), 0.0) << "the torques did not move the joint";
    const Recorded rec = recorded_in(p("orig.pcap"));
    const std::map<std::string, long>& recorded = rec.types;
    long master_frames = 0, module_frames = 0;
    for (const auto& [type, n] : recorded) (master_type(type) ? master_frames : module_frames) += n;
    ASSERT_GT(recorded.count("CONFIGURE"), 0u);
    ASSERT_EQ(recorded.at("D"), orig["counters"]["d_received"].get<long>() + orig["counters"]["d_too_old"].get<long>())
        << "the capture missed D frames";

    // 2. The replay onto a fresh daemon (another interface, so another MAC), captured too.
    VethPair veth("rp", "r");
    ASSERT_TRUE(veth.ok) << "cannot create the veth pair " << veth.a << "/" << veth.b;
    Daemon moduled = start_moduled(veth.b, p("replay_module.json"), p("replay_module.log"));
    ASSERT_GT(moduled.pid, 0);
    std::this_thread::sleep_for(std::chrono::milliseconds(200));  // the daemon is listening
    Daemon capture = start_capture(veth.a, p("replay.pcap"), p("replay_summary.json"), p("replay_dump.log"));
    const auto t0 = std::chrono::steady_clock::now();
    const RunResult rep = run_tool({VDC_REPLAY_BIN, "-r", p("orig.pcap"), "-i", veth.a, "--timed",
                                     "--priority", kPriority, "--json", p("replay.json")});
    const double replay_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    ASSERT_EQ(rep.exit_code, 0) << rep.out << rep.err;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    EXPECT_EQ(capture.stop(), 0) << slurp(p("replay_dump.log"));
    EXPECT_EQ(moduled.stop(), 0) << slurp(p("replay_module.log"));

    const json r = read_json(p("replay.json"));
    EXPECT_EQ(r["sent"].get<long>(), master_frames);
    EXPECT_EQ(r["errors"].get<long>(), 0);
    EXPECT_EQ(r["skipped_by_reason"].value("type", 0L), module_frames);
    EXPECT_EQ(r["skipped"].get<long>(), module_frames + r["skipped_by_reason"].value("not_vdc", 0L));
    EXPECT_EQ(r["sent_by_type"]["D"].get<long>(), recorded.at("D"));
    EXPECT_EQ(r["tagged"].get<long>(), 0);
    // The recorded module's frames went to the fresh daemon, found by its serial.
    const json fresh = read_json(p("replay_module.json"));
    ASSERT_EQ(r["unicast_map"].size(), 1u) << r.dump(2);
    EXPECT_EQ(r["unicast_map"].begin().value(), fresh["station"]);
    EXPECT_EQ(r["unicast_map"].begin().key(), module_mac);
    EXPECT_NE(fresh["station"], orig["station"]);
    // --timed: the replay took as long as the recorded master's frames did (discovery to the
    // last D), plus the wait for the fresh module's DISCOVERY_REPLY, during which its clock
    // stands still, and the start-up and the end of the program (well under 0.5 s).
    const double elapsed = r["elapsed_s"].get<double>(), waited = r["learn_wait_ms"].get<double>() * 1e-3;
    EXPECT_GE(elapsed, rec.master_span_s + waited) << "faster than recorded";
    EXPECT_LT(elapsed, rec.master_span_s + waited + 0.5) << "slower than recorded";
    const json master = read_json(p("master.json"));
    std::cout << "replay: " << r["sent"] << " frames in " << replay_s << " s (recorded " << rec.master_span_s
              << " s), max late " << r["max_late_us"] << " us; master cycles " << master.value("cycles", json()) << "\n";

    // The same torques applied: counts, the last torque and the joint state, exactly.
    for (const char* c : {"torque_commands", "d_received", "d_too_old", "d_late_applied", "a_replies", "a_requests", "torque_clamped",
                          "watchdog_trips", "limit_trips", "hardware_faults", "wrong_session", "foreign_source",
                          "stale_cycle", "crc_errors", "decode_errors"})
        EXPECT_EQ(fresh["counters"][c], orig["counters"][c]) << "counter " << c;
    EXPECT_EQ(fresh["state"], orig["state"]);
    EXPECT_EQ(fresh["session"], orig["session"]);
    EXPECT_EQ(fresh["joint"]["last_torque"].get<double>(), orig["joint"]["last_torque"].get<double>());
    EXPECT_EQ(fresh["joint"]["position"].get<double>(), orig["joint"]["position"].get<double>());
    EXPECT_EQ(fresh["joint"]["velocity"].get<double>(), orig["joint"]["velocity"].get<double>());
    // And every cycle's A reply: the joint's state after the torques before it.
    const auto before = a_replies(p("orig.pcap")), after = a_replies(p("replay.pcap"));
    ASSERT_GT(before.size(), 80u);
    EXPECT_EQ(after.size(), before.size());
    std::size_t differ = 0;
    for (const auto& [cycle, qv] : before) {
        const auto it = after.find(cycle);
        if (it == after.end() || it->second != qv) {
            if (++differ <= 5) ADD_FAILURE() << "cycle " << cycle << ": recorded q " << qv.first << ", qdot " << qv.second
                                             << "; replayed " << (it == after.end() ? "missing" : std::to_string(it->second.first));
        }
    }
    EXPECT_EQ(differ, 0u);
    if (!HasFailure()) fs::remove_all(dir);
}
