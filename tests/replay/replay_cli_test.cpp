// vdc-replay's command line (no privileges: every case fails before the interface is opened):
// each usage or input error exits 2 and says what is wrong.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "pcap_write.hpp"
#include "run_tool.hpp"

using vdc::dumptest::RunResult;
using vdc::dumptest::run_tool;

namespace {

struct Rec {
    std::int64_t ts_ns;
    std::vector<std::uint8_t> bytes;
};

std::string temp(const std::string& name) {
    return (std::filesystem::temp_directory_path() / ("vdc_replay_cli_" + std::to_string(::getpid()) + name)).string();
}

void expect_usage_error(const std::vector<std::string>& args, const std::string& says) {
    std::vector<std::string> argv{VDC_REPLAY_BIN};
    argv.insert(argv.end(), args.begin(), args.end());
    const RunResult r = run_tool(argv);
    EXPECT_EQ(r.exit_code, 2) << r.out << r.err;
    EXPECT_NE((r.out + r.err).find(says), std::string::npos) << "expected '" << says << "' in:\n" << r.out << r.err;
}

}  // namespace

TEST(ReplayCli, UsageErrorsExit2NamingTheProblem) {
    expect_usage_error({"-i", "lo"}, "--read");
    expect_usage_error({"-r", "x.pcap"}, "--interface");
    expect_usage_error({"-r", "x.pcap", "-i", "lo", "--type", "d,x"},
                       "'x' is not a message type (allowed: a_request, a_reply, b, c_reply, d,");
    expect_usage_error({"-r", "x.pcap", "-i", "lo", "--speed", "2"}, "--speed");
    expect_usage_error({"-r", "x.pcap", "-i", "lo", "--timed", "--rate", "10"}, "--rate");
    expect_usage_error({"-r", "x.pcap", "-i", "lo", "--unicast-to", "nowhere"}, "learn, recorded or a MAC");
    expect_usage_error({"-r", "x.pcap", "-i", "lo", "--source", "02:00"}, "is not a MAC address");
}

TEST(ReplayCli, AMissingOrNonEthernetCaptureIsAnInputError) {
    const std::string missing = temp("missing.pcap");
    expect_usage_error({"-r", missing, "-i", "lo"}, missing);
    const std::string can = temp("can.pcap");
    const std::vector<Rec> recs{{1'000'000'000, std::vector<std::uint8_t>(16, 0)}};
    vdc::dumptest::write_pcap_records(can, 227 /* DLT_CAN_SOCKETCAN */, recs, [](const Rec& r) { return r.bytes; });
    expect_usage_error({"-r", can, "-i", "lo"}, "is not Ethernet (DLT_EN10MB)");
    std::filesystem::remove(can);
}

// --candump: the Ethernet-only options are usage errors with it, -r and --candump exclude each
// other, a missing log names the file, and a line that is not candump's names file and line,
// all before the CAN interface is opened.
TEST(ReplayCli, CandumpLogErrorsExit2BeforeTheInterfaceIsOpened) {
    expect_usage_error({"--candump", "x.log", "-i", "can:vcan0", "--source", "02:00:00:00:00:01"}, "--source");
    expect_usage_error({"--candump", "x.log", "-i", "can:vcan0", "--unicast-to", "recorded"}, "--unicast-to");
    expect_usage_error({"--candump", "x.log", "-i", "can:vcan0", "--ethertype", "0x88b6"}, "--ethertype");
    expect_usage_error({"--candump", "x.log", "-r", "x.pcap", "-i", "vcan0"}, "--candump");
    expect_usage_error({"-i", "vcan0"}, "--candump LOG");
    expect_usage_error({"-r", "x.pcap", "-i", "can:vcan0"}, "a CAN log with --candump");
    const std::string missing = temp("missing.log");
    expect_usage_error({"--candump", missing, "-i", "can:vcan0"}, missing);
    const std::string bad = temp("bad.log");
    {
        std::ofstream out(bad);
        out << "(1702745000.000100) vcan0 204#8001020304\n(1702745000.000200) vcan0 20Z#00\n";
    }
    expect_usage_error({"--candump", bad, "-i", "can:vcan0"}, bad + ":2: identifier '20Z' is not hexadecimal");
    std::filesystem::remove(bad);
}
