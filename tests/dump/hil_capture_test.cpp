// A short HIL run (vdc-hil, 3 modules, 2 s) captured by an independent capturer, tcpdump on
// vdc-hil's bridge: vdc-dump --summary rebuilds every cycle the master ran and its loss
// counts agree with the master's JSON summary; with --auth required, vdc-dump --auth-key with
// the run's bus key checks every tag of the capture, and another key none (label hil, root).
#include <gtest/gtest.h>
#include <net/if.h>
#include <nlohmann/json.hpp>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <fcntl.h>
#include <filesystem>
#include <fstream>
#include <algorithm>
#include <iterator>
#include <map>
#include <set>
#include <thread>

#include "background.hpp"
#include "run_tool.hpp"
#include "uml_hil.hpp"
#include "vdcbus/robot/key_file.hpp"

namespace fs = std::filesystem;
using namespace vdc::dumptest;
using nlohmann::json;
using vdc::test::ensure_dev_shm;

namespace {

// Waits until vdc-hil (`hil`) has brought `link` up; what went wrong otherwise.
std::string wait_for_link(pid_t hil, const std::string& link, const std::string& hil_log) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(30);
    while (!link_up(link)) {
        int st = 0;
        if (::waitpid(hil, &st, WNOHANG) == hil) return "vdc-hil ended before " + link + " appeared:\n" + slurp(hil_log);
        if (std::chrono::steady_clock::now() > end) return link + " never came up";
        std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    return "";
}

// What a capture's `vdc-dump --summary --json` must share with the master's own summary of the
// same run: every cycle the master ran, each with its A request, none corrupt, and each
// module's lost replies.
void expect_summary_agrees(const json& master, const json& s, std::size_t modules) {
    const long cycles = master["cycles"].get<long>();
    // Every cycle the master ran is in the capture, each with its A request, none corrupt.
    EXPECT_EQ(s["cycles"].get<long>(), cycles);
    EXPECT_EQ(s["master"]["a_requests"].get<long>(), cycles);
    std::set<std::uint32_t> seen;
    for (const json& pc : s["per_cycle"]) {
        seen.insert(pc["cycle"].get<std::uint32_t>());
        EXPECT_FALSE(pc.contains("cut_by_capture_end")) << "cycle " << pc["cycle"];
    }
    ASSERT_EQ(seen.size(), static_cast<std::size_t>(cycles));
    EXPECT_EQ(*seen.rbegin() - *seen.begin() + 1, static_cast<std::uint32_t>(cycles)) << "cycles are consecutive";
    EXPECT_EQ(s["crc_errors"], 0);
    // Loss: the master counts a reply lost when it is missing at its phase's deadline; the
    // capture sees that as a reply that never came, came after the next phase's frame (the
    // master sends B/D only after the deadline) or after A request + deadline (the master's
    // wake-up precedes its A request). So every capture-lost reply is master-lost; the
    // converse can miss only replies captured just before A request + deadline, within the
    // wake-up → send latency (near_deadline, margin 50 us). Usually the counts are equal.
    const json& names = master["module_names"];
    ASSERT_EQ(names.size(), modules);
    long near_total = 0;
    for (std::size_t k = 0; k < names.size(); ++k) {
        const std::string name = names[k].get<std::string>();
        const long want = master["lost_replies"]["per_module"].value(name, 0L);
        const json& mod = s["modules"][std::to_string(k + 1)];
        const long got = mod["lost"].get<long>(), near = mod["near_deadline"].get<long>();
        near_total += near;
        EXPECT_LE(got, want) << name << ": the capture shows a loss the master did not count";
        EXPECT_LE(want - got, near) << name << ": master lost " << want << ", capture " << got << ", near deadline " << near;
    }
    std::cout << "lost replies: master " << master["lost_replies"]["total"] << ", capture " << s["lost_replies"]
              << " (near deadline " << near_total << ")\n";
    const long complete = s["complete_cycles"].get<long>();
    EXPECT_LE(complete, cycles);
    if (master["lost_replies"]["total"].get<long>() == 0) {
        EXPECT_EQ(complete, cycles);
    }
    std::cout << "master comm_us p50 " << master["comm_us"]["p50"] << ", capture comm_us p50 " << s["comm_us"]["p50"]
              << "; complete cycles " << complete << " of " << cycles << "\n";
}

TEST(DumpHil, TcpdumpCaptureOfAHilRunAgreesWithTheMaster) {
    ASSERT_EQ(::geteuid(), 0) << "needs root (vdc-hil namespaces, bridge, tcpdump)";
    ASSERT_EQ(run_tool({"tcpdump", "--version"}).exit_code, 0) << "tcpdump is not installed";
    Cleanup c;
    c.dir = fs::temp_directory_path() / ("vdc_dump_hil_" + std::to_string(::getpid()));
    fs::create_directories(c.dir);
    const std::string bridge = "vdcd" + std::to_string(::getpid() % 10000000);
    const std::string hil_json = (c.dir / "hil.json").string(), cap = (c.dir / "bridge.pcap").string();
    const pid_t hil = spawn_bg({VDC_HIL_BIN, "--modules", "3", "--duration", "2", "--rate", "1000", "--bridge", bridge,
                                "--json", hil_json, "--quiet"},
                               (c.dir / "hil.log").string());
    ASSERT_GT(hil, 0);
    c.pids.push_back(hil);
    // Start the capture as soon as the bridge exists: vdc-hil starts the master only after
    // the arm and the daemons are up (hundreds of ms later).
    const std::string why = wait_for_link(hil, bridge, (c.dir / "hil.log").string());
    ASSERT_TRUE(why.empty()) << why;
    int st = 0;
    const pid_t tcpdump = spawn_bg({"tcpdump", "--immediate-mode", "-U", "-B", "65536", "-Z", "root", "-i", bridge, "-w", cap, "ether",
                                    "proto", "0x88b5"},
                                   (c.dir / "tcpdump.log").string());
    ASSERT_GT(tcpdump, 0);
    c.pids.insert(c.pids.begin(), tcpdump);
    ASSERT_TRUE(wait_for(hil, std::chrono::seconds(120), &st)) << "vdc-hil did not finish";
    // tcpdump ends by itself when the bridge is deleted; otherwise stop it.
    int tst = 0;
    if (!wait_for(tcpdump, std::chrono::seconds(2), &tst)) {
        ::kill(tcpdump, SIGINT);
        wait_for(tcpdump, std::chrono::seconds(5), &tst);
    }
    // A frame the kernel dropped before tcpdump read it would look like a lost message.
    const std::string tlog = slurp((c.dir / "tcpdump.log").string());
    EXPECT_NE(tlog.find("\n0 packets dropped by kernel"), std::string::npos) << tlog;
    std::ifstream jf(hil_json);
    ASSERT_TRUE(jf.good()) << "no JSON from vdc-hil:\n" << slurp((c.dir / "hil.log").string());
    const json master = json::parse(jf);
    const long cycles = master["cycles"].get<long>();
    ASSERT_GT(cycles, 0) << "the master ran no cycle: " << master["failure"].dump();
    if (!master["failure"].is_null())
        std::cout << "note: vdc-hil reported a failure (the comparison still holds): " << master["failure"] << "\n";

    // vdc-hil runs the master with its default deadlines: A replies due 0.35 period, C replies
    // 0.8 period after its wake-up (vdc-master --a-deadline/--c-deadline; 1 kHz here).
    const RunResult d = run_tool({VDC_DUMP_BIN, "-r", cap, "--summary", "--json", "--a-deadline-us", "350",
                                  "--c-deadline-us", "800"});
    ASSERT_EQ(d.exit_code, 0) << d.err << "\n" << slurp((c.dir / "tcpdump.log").string());
    expect_summary_agrees(master, json::parse(d.out), 3);
}

// Verdicts per type of vdc-dump --json's messages: type -> verdict -> count.
std::map<std::string, std::map<std::string, long>> verdicts(const std::string& out) {
    std::map<std::string, std::map<std::string, long>> v;
    for (const json& m : json_lines(out)) {
        if (!m.contains("auth") || m["auth"].is_null()) continue;  // not a vdc message, or its CRC failed
        const json& a = m["auth"];
        v[m["type"].get<std::string>()][a["verdict"].is_null() ? "none" : a["verdict"].get<std::string>()]++;
    }
    return v;
}

long count_of(const std::map<std::string, std::map<std::string, long>>& v, const std::string& type,
              const std::string& verdict) {
    const auto t = v.find(type);
    if (t == v.end()) return 0;
    const auto n = t->second.find(verdict);
    return n == t->second.end() ? 0 : n->second;
}

// vdc-hil --auth required at its defaults otherwise (3 modules, 2 s), captured on its bridge from
// the moment it is up: vdc-dump with the run's bus key (kept with the logs) follows the session
// (CONFIGURE, the acceptances) and every tagged message checks, the bus-keyed discovery before
// the first CONFIGURE included; none is bad, none has no key, none is untagged. With another
// key every message is bad.
TEST(DumpHil, WithTheRunsBusKeyEveryTagOfAnAuthRunChecks) {
    ASSERT_EQ(::geteuid(), 0) << "needs root (vdc-hil namespaces, bridge, tcpdump)";
    ASSERT_EQ(run_tool({"tcpdump", "--version"}).exit_code, 0) << "tcpdump is not installed";
    Cleanup c;
    c.dir = fs::temp_directory_path() / ("vdc_dump_hil_auth_" + std::to_string(::getpid()));
    fs::create_directories(c.dir);
    const std::string bridge = "vdca" + std::to_string(::getpid() % 10000000);
    const std::string hil_json = (c.dir / "hil.json").string(), cap = (c.dir / "bridge.pcap").string();
    const fs::path logs = c.dir / "logs";
    const pid_t hil = spawn_bg({VDC_HIL_BIN, "--modules", "3", "--duration", "2", "--auth", "required", "--bridge", bridge,
                                "--keep-logs", logs.string(), "--json", hil_json, "--quiet"},
                               (c.dir / "hil.log").string());
    ASSERT_GT(hil, 0);
    c.pids.push_back(hil);
    const std::string why = wait_for_link(hil, bridge, (c.dir / "hil.log").string());
    ASSERT_TRUE(why.empty()) << why;
    const pid_t tcpdump = spawn_bg({"tcpdump", "--immediate-mode", "-U", "-B", "65536", "-Z", "root", "-i", bridge, "-w",
                                    cap, "ether", "proto", "0x88b5"},
                                   (c.dir / "tcpdump.log").string());
    ASSERT_GT(tcpdump, 0);
    c.pids.insert(c.pids.begin(), tcpdump);
    int st = 0;
    ASSERT_TRUE(wait_for(hil, std::chrono::seconds(120), &st)) << "vdc-hil did not finish";
    int tst = 0;
    if (!wait_for(tcpdump, std::chrono::seconds(2), &tst)) {
        ::kill(tcpdump, SIGINT);
        wait_for(tcpdump, std::chrono::seconds(5), &tst);
    }
    std::ifstream jf(hil_json);
    ASSERT_TRUE(jf.good()) << "no JSON from vdc-hil:\n" << slurp((c.dir / "hil.log").string());
    const json master = json::parse(jf);
    ASSERT_TRUE(master["failure"].is_null()) << master["failure"] << "\n" << slurp((c.dir / "hil.log").string());
    ASSERT_GT(master["cycles"].get<long>(), 0);
    const std::string key = (logs / "bus.key").string();
    ASSERT_TRUE(fs::exists(key)) << "vdc-hil --keep-logs did not keep the run's bus key";

    const RunResult d = run_tool({VDC_DUMP_BIN, "--auth-key", key, "-r", cap, "--json", "-"});
    ASSERT_EQ(d.exit_code, 0) << d.err;
    const auto v = verdicts(d.out);
    long ok = 0;
    for (const auto& [type, by] : v)
        for (const auto& [verdict, n] : by) {
            EXPECT_EQ(verdict, "ok") << n << " " << type << " message(s) " << verdict;
            if (verdict == "ok") ok += n;
        }
    std::cout << "tagged messages checked ok: " << ok << "\n";
    for (const char* t : {"DISCOVERY_REQUEST", "DISCOVERY_REPLY", "CONFIGURE", "STATUS_REPORT", "STATE_COMMAND",
                          "A_REQUEST", "A_REPLY", "B", "C_REPLY", "D"})
        EXPECT_GT(count_of(v, t, "ok"), 0) << "no " << t << " checked ok";
    EXPECT_GE(count_of(v, "CONFIGURE", "ok"), 3) << "one CONFIGURE per module";
    // Before the first CONFIGURE everything is under the bus key, and checks.
    long before = 0;
    for (const json& m : json_lines(d.out)) {
        if (m["auth"].is_null()) continue;
        if (m["type"] == "CONFIGURE") break;
        EXPECT_EQ(m["auth"]["role"], "bus") << m.dump();
        EXPECT_EQ(m["auth"]["verdict"], "ok") << m.dump();
        ++before;
    }
    EXPECT_GE(before, 4) << "discovery (a request, 3 replies) precedes the first CONFIGURE";
    const RunResult s = run_tool({VDC_DUMP_BIN, "--auth-key", key, "-r", cap, "--summary", "--json", "-"});
    ASSERT_EQ(s.exit_code, 0) << s.err;
    const json a = json::parse(s.out)["auth"];
    EXPECT_EQ(a["tagged"], ok);
    EXPECT_EQ(a["ok"], ok);
    EXPECT_EQ(a["bad"], 0);
    EXPECT_EQ(a["no_key"], 0);
    EXPECT_EQ(a["untagged"], 0);

    // Another key of the same id: nothing checks, and no session key can be derived.
    const std::string other = (c.dir / "other.key").string();
    vdc::write_new_bus_key(other, 1);
    const RunResult o = run_tool({VDC_DUMP_BIN, "--auth-key", other, "-r", cap, "--json", "-"});
    ASSERT_EQ(o.exit_code, 0) << o.err;
    long bad = 0;
    for (const auto& [type, by] : verdicts(o.out))
        for (const auto& [verdict, n] : by) {
            EXPECT_EQ(verdict, "bad") << n << " " << type << " message(s) " << verdict << " under another key";
            if (verdict == "bad") bad += n;
        }
    EXPECT_EQ(bad, ok);
}

// The same on CAN FD (vdc-hil --bus can, label can: inside User-Mode Linux here), captured
// twice by tools of the field: `candump -l` (can-utils) and tcpdump on the vcan (a
// DLT_CAN_SOCKETCAN pcap). vdc-dump reads both, reassembles the segments and rebuilds the
// same cycles as the master, with its lost replies per module; the two captures agree. Module
// 2's daemon (one per module here) is stopped for 0.4 s mid-run (SIGSTOP, SIGCONT), so the run
// has losses to count. The programs run at their shipped defaults; 0.4 s is 10 periods, less
// than the master's default hold of 50, so the arm is never held (a hold and a resume count
// cycles by the master's own rules, which a capture cannot see). 25 Hz, 6 s: in the guest
// every frame costs each capturer a wake-up (~1 ms of its CPU).
TEST(DumpHilCan, CandumpLogAndPcapOfACanRunAgreeWithTheMaster) {
    ASSERT_EQ(::geteuid(), 0) << "needs root (vcan, SCHED_FIFO)";
    ensure_dev_shm();
    Cleanup c;
    c.dir = fs::temp_directory_path() / ("vdc_dump_hil_can_" + std::to_string(::getpid()));
    fs::create_directories(c.dir);
    const std::string hil_json = (c.dir / "hil.json").string(), cap = (c.dir / "can.pcap").string();
    std::vector<std::string> argv{VDC_HIL_BIN, "--bus", "can", "--robot",
                                  std::string(VDCBUS_SOURCE_DIR) + "/tests/canopen/geared3.yaml", "--rate", "25",
                                  "--duration", "6", "--clock", "lockstep", "--floor-cycles", "0", "--daemons",
                                  "per-module", "--keep-logs", (c.dir / "logs").string(), "--json", hil_json,
                                  "--quiet"};
    if (::sysconf(_SC_NPROCESSORS_ONLN) < 2)
        for (const char* a : {"--sim-cpu", "0", "--master-cpu", "0", "--host-cpu", "0", "--host-spin-us", "0"})
            argv.push_back(a);
    const pid_t hil = spawn_bg(argv, (c.dir / "hil.log").string());
    ASSERT_GT(hil, 0);
    c.pids.push_back(hil);
    const std::string link = "vdc" + std::to_string(hil) + "cb";  // the run's vcan (tools/vdc_hil/src/naming.hpp)
    const std::string why = wait_for_link(hil, link, (c.dir / "hil.log").string());
    ASSERT_TRUE(why.empty()) << why;
    // A CAN record is at most 72 bytes: a small snap length keeps libpcap's buffer for many.
    const pid_t tcpdump = spawn_bg({"tcpdump", "--immediate-mode", "-U", "-s", "128", "-B", "8192", "-Z", "root", "-i",
                                    link, "-w", cap},
                                   (c.dir / "tcpdump.log").string());
    ASSERT_GT(tcpdump, 0);
    c.pids.insert(c.pids.begin(), tcpdump);
    const pid_t candump = spawn_bg({"sh", "-c", "cd " + c.dir.string() + " && exec candump -l " + link},
                                   (c.dir / "candump.out").string());
    ASSERT_GT(candump, 0);
    c.pids.insert(c.pids.begin(), candump);
    // 40 cycles into the run (the master's CSV), module 2's daemon stops answering for 0.4 s.
    const auto csv_rows = [&] {
        std::ifstream f(c.dir / "logs" / "master.csv");
        return std::count(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>(), '\n');
    };
    const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(60);
    while (csv_rows() < 41 && std::chrono::steady_clock::now() < until)
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
    ASSERT_GE(csv_rows(), 41) << "the master did not run 40 cycles:\n" << slurp((c.dir / "hil.log").string());
    const RunResult pg = run_tool({"pgrep", "-f", "vdc-moduled --bus can:" + link + " --module 2 "});
    const pid_t daemon2 = static_cast<pid_t>(std::atol(pg.out.c_str()));
    ASSERT_GT(daemon2, 0) << "no daemon of module 2: " << pg.out << pg.err;
    ::kill(daemon2, SIGSTOP);
    std::this_thread::sleep_for(std::chrono::milliseconds(400));
    ::kill(daemon2, SIGCONT);
    int st = 0;
    ASSERT_TRUE(wait_for(hil, std::chrono::seconds(150), &st)) << "vdc-hil did not finish";
    // Both end when the vcan is deleted at teardown (ENODEV); SIGINT otherwise, after they had
    // time to read what is queued (the guest's one CPU runs them late).
    for (const pid_t p : {tcpdump, candump}) {
        int pst = 0;
        if (!wait_for(p, std::chrono::seconds(3), &pst)) {
            ::kill(p, SIGINT);
            wait_for(p, std::chrono::seconds(5), &pst);
        }
    }
    const std::string tlog = slurp((c.dir / "tcpdump.log").string());
    EXPECT_NE(tlog.find("\n0 packets dropped by kernel"), std::string::npos) << tlog;
    std::ifstream jf(hil_json);
    ASSERT_TRUE(jf.good()) << "no JSON from vdc-hil:\n" << slurp((c.dir / "hil.log").string());
    const json master = json::parse(jf);
    ASSERT_TRUE(master["failure"].is_null()) << master["failure"] << "\n" << slurp((c.dir / "hil.log").string());
    ASSERT_GE(master["cycles"].get<long>(), 100);
    EXPECT_EQ(master["held_cycles"].get<long>(), 0) << "the pause held the arm";
    EXPECT_GE(master["lost_replies"]["per_module"]["m2"].get<long>(), 4) << "the pause cost module 2 no reply";
    std::string log;
    for (const auto& e : fs::directory_iterator(c.dir))
        if (e.path().filename().string().rfind("candump-", 0) == 0) log = e.path().string();
    ASSERT_FALSE(log.empty()) << "candump wrote no log: " << slurp((c.dir / "candump.out").string());

    // Deadlines as the master's defaults at 25 Hz: A 0.35, C 0.8 of the 40 ms period.
    const std::vector<std::string> deadlines{"--summary", "--json", "--a-deadline-us", "14000", "--c-deadline-us", "32000"};
    auto summary_of = [&](const std::vector<std::string>& input) {
        std::vector<std::string> a{VDC_DUMP_BIN};
        a.insert(a.end(), input.begin(), input.end());
        a.insert(a.end(), deadlines.begin(), deadlines.end());
        const RunResult d = run_tool(a);
        EXPECT_EQ(d.exit_code, 0) << d.err;
        return d.exit_code == 0 ? json::parse(d.out) : json::object();
    };
    const json from_pcap = summary_of({"-r", cap});
    const json from_log = summary_of({"--candump", log});
    std::cout << "pcap:\n";
    expect_summary_agrees(master, from_pcap, 3);
    std::cout << "candump -l log:\n";
    expect_summary_agrees(master, from_log, 3);
    EXPECT_EQ(from_pcap["link"], "can");
    EXPECT_EQ(from_pcap["lost_replies"], from_log["lost_replies"]);
    EXPECT_EQ(from_pcap["complete_cycles"], from_log["complete_cycles"]);
}

}  // namespace
