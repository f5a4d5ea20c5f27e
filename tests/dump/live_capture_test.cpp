// vdc-dump -i on a veth pair (label veth, root): the scenario's frames injected on one end
// with libpcap are captured on the other with the default BPF filter (a frame of another
// EtherType is injected too and must not appear), -c stops the capture, -w keeps a copy that
// reads back to the same summary. Live timestamps differ from the file's, so only counts
// (which depend on order, not time) are compared with the file run.
#include <gtest/gtest.h>
#include <net/if.h>
#include <nlohmann/json.hpp>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <thread>

#include "run_tool.hpp"
#include "scenario.hpp"

namespace fs = std::filesystem;
using namespace vdc::dumptest;
using nlohmann::json;

namespace {

int sh(const std::string& cmd) { return std::system(cmd.c_str()); }

struct VethPair {
    std::string a, b;
    explicit VethPair(const std::string& suffix) : a("vdcdA" + suffix), b("vdcdB" + suffix) {
        sh("ip link del " + a + " 2>/dev/null");  // stale debris of an earlier run with this pid
        ok = sh("ip link add " + a + " type veth peer name " + b) == 0 &&
             sh("sysctl -qw net.ipv6.conf." + a + ".disable_ipv6=1 net.ipv6.conf." + b + ".disable_ipv6=1") == 0 &&
             sh("ip link set " + a + " up && ip link set " + b + " up") == 0;
    }
    ~VethPair() { sh("ip link del " + a + " 2>/dev/null"); }
    bool ok = false;
};

TEST(DumpLive, CapturesWithTheDefaultFilterAndStopsAtCount) {
    if (::geteuid() != 0) GTEST_SKIP() << "needs root (veth pair, live capture)";
    VethPair veth(std::to_string(::getpid()));
    ASSERT_TRUE(veth.ok) << "could not create the veth pair " << veth.a << "/" << veth.b;
    const fs::path dir = fs::temp_directory_path() / ("vdc_dump_live_" + std::to_string(::getpid()));
    fs::create_directories(dir);
    const std::vector<Frame> frames = make_scenario();
    const std::string file = (dir / "s.pcap").string(), copy = (dir / "live.pcap").string();
    write_pcap(file, frames);

    RunResult live;
    std::thread capture([&] {
        // timeout: if frames went missing, SIGINT ends the capture (summary printed, counts fail)
        live = run_tool({"timeout", "-s", "INT", "20", VDC_DUMP_BIN, "-i", veth.b, "-c", std::to_string(frames.size()), "--summary", "--json", "-w", copy});
    });
    std::this_thread::sleep_for(std::chrono::milliseconds(500));  // the capture is open
    char err[PCAP_ERRBUF_SIZE] = {};
    pcap_t* tx = pcap_open_live(veth.a.c_str(), 65535, 0, 10, err);
    ASSERT_NE(tx, nullptr) << err;
    std::vector<std::uint8_t> other = frames.front().bytes;
    other[12] = 0x08;  // IPv4 EtherType: the BPF filter must drop it
    other[13] = 0x00;
    EXPECT_EQ(pcap_inject(tx, other.data(), other.size()), static_cast<int>(other.size()));
    for (const Frame& f : frames) {
        EXPECT_EQ(pcap_inject(tx, f.bytes.data(), f.bytes.size()), static_cast<int>(f.bytes.size()));
        std::this_thread::sleep_for(std::chrono::microseconds(200));  // keep the capture order
    }
    pcap_close(tx);
    capture.join();
    ASSERT_EQ(live.signal, 0);
    ASSERT_EQ(live.exit_code, 0) << live.err;
    const json s = json::parse(live.out);
    EXPECT_EQ(s["frames"], frames.size());
    EXPECT_EQ(s["other_frames"], 0);
    EXPECT_EQ(s["cycles"], 5);
    EXPECT_EQ(s["complete_cycles"], 3);
    EXPECT_EQ(s["modules"]["1"]["crc_errors"], 1);
    EXPECT_EQ(s["modules"]["2"]["lost"], 1);
    EXPECT_EQ(s["modules"]["2"]["out_of_order"], 1);
    EXPECT_EQ(s["modules"]["3"]["duplicate"], 1);
    const RunResult reread = run_tool({VDC_DUMP_BIN, "-r", copy, "--summary", "--json"});
    ASSERT_EQ(reread.exit_code, 0) << reread.err;
    EXPECT_EQ(json::parse(reread.out), s);
    fs::remove_all(dir);
}

TEST(DumpLive, NoSuchInterfaceIsAUsageError) {
    if (::geteuid() != 0) GTEST_SKIP() << "needs root";
    const RunResult r = run_tool({VDC_DUMP_BIN, "-i", "vdcnoif" + std::to_string(::getpid() % 10000), "-c", "1"});
    EXPECT_EQ(r.signal, 0);
    EXPECT_EQ(r.exit_code, 2);
    EXPECT_FALSE(r.err.empty());
}

}  // namespace
