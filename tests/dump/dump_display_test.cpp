// vdc-dump's text for people on a capture written here (management and cyclic messages of one
// module's start-up, then a fault): management bodies and fault bits by name, the display
// filter (--type, --address) and every --time mode, asserted as printed.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "pcap_write.hpp"
#include "run_tool.hpp"
#include "vdcbus/protocol/cyclic.hpp"
#include "vdcbus/protocol/ethernet.hpp"
#include "vdcbus/protocol/management.hpp"

namespace fs = std::filesystem;
using namespace vdc;
using namespace vdc::dumptest;
using nlohmann::json;

namespace {

struct Rec {
    std::int64_t ts_ns;
    std::vector<std::uint8_t> bytes;
};

constexpr std::int64_t kT0 = 1'700'000'000'000'000'000LL;  // 2023-11-14 22:13:20 UTC
const proto::MacAddress kMaster{0x02, 0, 0, 0, 0, 0x01}, kModule{0x02, 0, 0, 0, 1, 3};

// One module (address 3) discovered, its descriptor read, configured and enabled, then a
// fault report a second later and one cycle of three modules. Offsets in us after kT0:
//   0 DISCOVERY_REQUEST, 120 DISCOVERY_REPLY, 200 DESCRIPTOR_READ_REQUEST, 250 its reply,
//   300 CONFIGURE, 350 STATUS_REPORT (configured), 400 STATE_COMMAND enable,
//   1000400 STATUS_REPORT (fault), 1001000 A_REQUEST 1..3, 1001050 A_REPLY 3, 1001060 A_REPLY 1,
//   1001400 D 1..3.
std::vector<Rec> make_startup() {
    using namespace proto;
    ProtocolConfig cfg;
    std::vector<Rec> out;
    std::vector<std::uint8_t> buf(kEthMaxPayload);
    auto emit = [&](std::int64_t us, const MacAddress& src, const MacAddress& dst, const Encoded& e) {
        if (!e.ok()) throw std::runtime_error("encode failed");
        Rec r{kT0 + us * 1000, std::vector<std::uint8_t>(kEthMaxFrame, 0)};
        std::copy(buf.begin(), buf.begin() + static_cast<long>(e.length), r.bytes.begin() + kEthHeaderBytes);
        const Encoded fin = finish_eth_frame(r.bytes, EthHeader{dst, src, cfg.ethertype}, e.length);
        if (!fin.ok()) throw std::runtime_error("frame failed");
        r.bytes.resize(fin.length);
        out.push_back(std::move(r));
    };
    const MessageContext none{0, 0, 1, {}};
    emit(0, kMaster, cfg.group_mac, encode_discovery_request(buf, none, Profile::compact16));
    DiscoveryReply d;
    d.name = fixed_text<32>("m3");
    d.serial = fixed_text<16>("SN-3");
    d.firmware_major = 1;
    d.firmware_minor = 2;
    d.firmware_patch = 3;
    d.descriptor_length = 1234;
    d.descriptor_hash[0] = 0xab;
    d.descriptor_hash[1] = 0xcd;
    d.descriptor_hash[2] = 0xef;
    d.descriptor_hash[3] = 0x01;
    d.descriptor_hash[4] = 0x99;
    d.profiles = kProfileCompact16Bit | kProfileFull32Bit;
    emit(120, kModule, kMaster, encode_discovery_reply(buf, {0, 0, 0, {}}, Profile::compact16, 0, d));
    emit(200, kMaster, kModule, encode_descriptor_read_request(buf, none, Profile::compact16, 0, {512, 256}));
    const std::string chunk = "abc";
    DescriptorReadReply rr;
    rr.offset = 512;
    rr.total_length = 1234;
    rr.chunk = {reinterpret_cast<const std::uint8_t*>(chunk.data()), chunk.size()};
    emit(250, kModule, kMaster, encode_descriptor_read_reply(buf, {0, 0, 0, {}}, Profile::compact16, 0, rr));
    Configure c;
    c.address = 3;
    c.profile = Profile::compact16;
    c.session = 0x4242;
    c.cycle_rate_hz = 500;
    emit(300, kMaster, kModule, encode_configure(buf, none, Profile::compact16, 0, c));
    StatusReport ok;
    ok.state = ModuleState::configured;
    ok.reason = ReportReason::configure_reply;
    ok.result = ReportResult::accepted;
    emit(350, kModule, kMaster, encode_status_report(buf, {0, 0x4242, 1, {}}, Profile::compact16, 3, ok));
    emit(400, kMaster, cfg.group_mac,
         encode_state_command(buf, {0, 0x4242, 1, {}}, Profile::compact16, 3, StateCommandCode::enable));
    StatusReport bad;
    bad.state = ModuleState::fault;
    bad.reason = ReportReason::fault_raised;
    bad.result = ReportResult::accepted;
    bad.fault_bits = fault::cycle_watchdog | fault::encoder;
    bad.saturation_count = 7;
    emit(1000400, kModule, kMaster,
         encode_status_report(buf, {0, 0x4242, 4 | kStatusFault, {}}, Profile::compact16, 3, bad));
    const MessageContext cyc{7, 0x4242, 2, {}};
    emit(1001000, kMaster, cfg.group_mac, encode_a_request(buf, cfg, cyc, 1, 3));
    emit(1001050, kModule, kMaster, encode_a_reply(buf, cfg, cyc, 3, kPkgEnabled, CommA{0.5, false, 0.0}));
    emit(1001060, {0x02, 0, 0, 0, 1, 1}, kMaster, encode_a_reply(buf, cfg, cyc, 1, kPkgEnabled, CommA{0.125, false, 0.0}));
    const std::vector<CommD> ds{{1.0}, {2.0}, {3.0}};
    emit(1001400, kMaster, cfg.group_mac, encode_d(buf, cfg, cyc, 1, ds));
    return out;
}

std::vector<std::string> lines(const std::string& s) {
    std::vector<std::string> v;
    std::istringstream in(s);
    for (std::string l; std::getline(in, l);) v.push_back(l);
    return v;
}

// The message lines (not the package lines, which start with two spaces).
std::vector<std::string> message_lines(const std::string& s) {
    std::vector<std::string> v;
    for (const std::string& l : lines(s))
        if (l.rfind("  ", 0) != 0) v.push_back(l);
    return v;
}

class DumpDisplay : public ::testing::Test {
protected:
    void SetUp() override {
        dir_ = fs::temp_directory_path() / ("vdc_dump_display_" + std::to_string(::getpid()) + "_" +
                                            ::testing::UnitTest::GetInstance()->current_test_info()->name());
        fs::create_directories(dir_);
        file_ = (dir_ / "startup.pcap").string();
        write_pcap_records(file_, DLT_EN10MB, make_startup(), [](const Rec& r) { return r.bytes; });
    }
    void TearDown() override { fs::remove_all(dir_); }
    RunResult dump(std::vector<std::string> args) {
        args.insert(args.begin(), {VDC_DUMP_BIN, "-r", file_});
        return run_tool(args);
    }
    fs::path dir_;
    std::string file_;
};

}  // namespace

TEST_F(DumpDisplay, ManagementBodiesStatesAndFaultsByName) {
    const RunResult r = dump({});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto m = message_lines(r.out);
    ASSERT_EQ(m.size(), 12u) << r.out;
    EXPECT_NE(m[1].find("DISCOVERY_REPLY cycle 0 addr 0x00"), std::string::npos) << m[1];
    EXPECT_NE(m[1].find(" crc ok name \"m3\" serial \"SN-3\" firmware 1.2.3 descriptor 1234 bytes hash abcdef01... "
                        "profiles compact16,full32 state unconfigured"),
              std::string::npos)
        << m[1];
    EXPECT_NE(m[2].find("DESCRIPTOR_READ_REQUEST cycle 0 addr 0x00"), std::string::npos) << m[2];
    EXPECT_NE(m[2].find(" crc ok offset 512 length 256"), std::string::npos) << m[2];
    EXPECT_NE(m[3].find(" crc ok offset 512 length 3 of 1234"), std::string::npos) << m[3];
    EXPECT_NE(m[4].find(" crc ok address 3 profile compact16 session 0x4242 rate 500 Hz scales q 12.5664 rad, qdot 8 "
                        "rad/s, v 4 m/s, w 8 rad/s, g 16 m/s^2, f 400 N, m 100 N*m, D 100 N*m"),
              std::string::npos)
        << m[4];
    EXPECT_NE(m[5].find("STATUS_REPORT cycle 0 addr 0x03 session 0x4242 status 0x0001 [configured]"), std::string::npos)
        << m[5];
    EXPECT_NE(m[5].find(" crc ok state configured reason configure_reply result accepted faults none saturations 0"),
              std::string::npos)
        << m[5];
    EXPECT_NE(m[6].find("STATE_COMMAND cycle 0 addr 0x03 session 0x4242 status 0x0001 [idle]"), std::string::npos) << m[6];
    EXPECT_NE(m[6].find(" crc ok command enable"), std::string::npos) << m[6];
    EXPECT_NE(m[7].find("status 0x000c [fault,FAULT]"), std::string::npos) << m[7];
    EXPECT_NE(m[7].find(" crc ok state fault reason fault_raised result accepted faults encoder|cycle_watchdog "
                        "saturations 7"),
              std::string::npos)
        << m[7];

    // JSON: the same names beside the numbers.
    const RunResult j = dump({"--json", "--type", "status_report,discovery_reply"});
    ASSERT_EQ(j.exit_code, 0) << j.err;
    const auto js = json_lines(j.out);
    ASSERT_EQ(js.size(), 3u) << j.out;
    EXPECT_EQ(js[0]["body"]["profile_names"], "compact16,full32");
    EXPECT_EQ(js[0]["body"]["serial"], "SN-3");
    EXPECT_EQ(js[2]["body"]["state"], "fault");
    EXPECT_EQ(js[2]["body"]["reason"], 2);
    EXPECT_EQ(js[2]["body"]["reason_name"], "fault_raised");
    EXPECT_EQ(js[2]["body"]["result_name"], "accepted");
    EXPECT_EQ(js[2]["body"]["fault_bits"], 0x14);
    EXPECT_EQ(js[2]["body"]["faults"], "encoder|cycle_watchdog");
    EXPECT_EQ(js[2]["status_bits"]["state_name"], "fault");
}

TEST_F(DumpDisplay, TypeAndAddressFilters) {
    // D and A replies of module 3: its A reply, and D with module 3's package only.
    RunResult r = dump({"--type", "d,A_REPLY", "--address", "3"});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    auto l = lines(r.out);
    ASSERT_EQ(l.size(), 4u) << r.out;
    EXPECT_NE(l[0].find("A_REPLY cycle 7 addr 0x03"), std::string::npos) << l[0];
    EXPECT_EQ(l[1].rfind("  module 3 [0x04 enabled] q 0.4999998", 0), 0u) << l[1];  // 0.5 within a compact16 step
    EXPECT_NE(l[2].find(" D cycle 7 addr 0xff"), std::string::npos) << l[2];
    EXPECT_NE(l[2].find(" modules 1..3"), std::string::npos) << l[2];
    EXPECT_EQ(l[3].rfind("  module 3 [0x00] D 2.99", 0), 0u) << l[3];  // 3 N*m within a compact16 step

    // By type alone: both status reports; "module" is every module type (7 of the 12).
    r = dump({"--type", "status_report"});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_EQ(message_lines(r.out).size(), 2u) << r.out;
    r = dump({"--type", "module"});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_EQ(message_lines(r.out).size(), 6u) << r.out;
    // By address alone: module 1 is in A_REQUEST's and D's range and sent one A reply.
    r = dump({"--address", "1"});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto m1 = message_lines(r.out);
    ASSERT_EQ(m1.size(), 3u) << r.out;
    EXPECT_NE(m1[0].find("A_REQUEST"), std::string::npos);
    EXPECT_NE(m1[1].find("A_REPLY cycle 7 addr 0x01"), std::string::npos);
    EXPECT_NE(m1[2].find(" D cycle 7"), std::string::npos);
    // Several addresses, comma-separated or repeated: module 3's management messages too.
    r = dump({"--address", "1,3", "--type", "configure,d"});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_EQ(message_lines(r.out).size(), 1u) << r.out;  // CONFIGURE's header address is 0: unconfigured
    r = dump({"--address", "0", "--address", "3", "--type", "configure,d"});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_EQ(message_lines(r.out).size(), 2u) << r.out;

    // Usage errors: exit 2, saying what is allowed.
    r = dump({"--type", "d,e"});
    EXPECT_EQ(r.exit_code, 2);
    EXPECT_NE(r.err.find("--type: 'e' is not a message type (allowed: a_request, a_reply, b, c_reply, d,"),
              std::string::npos)
        << r.err;
    EXPECT_TRUE(r.out.empty()) << r.out;
    r = dump({"--address", "256"});
    EXPECT_EQ(r.exit_code, 2) << r.out;
    r = dump({"--type", "d", "--summary"});
    EXPECT_EQ(r.exit_code, 2) << r.out;
}

TEST_F(DumpDisplay, EveryTimeMode) {
    const auto first_stamps = [&](const std::string& mode, std::vector<std::string> extra = {}) {
        std::vector<std::string> args{"--time", mode};
        args.insert(args.end(), extra.begin(), extra.end());
        const RunResult r = dump(args);
        EXPECT_EQ(r.exit_code, 0) << r.err;
        std::vector<std::string> stamps;
        for (const std::string& l : message_lines(r.out)) stamps.push_back(l.substr(0, l.find(" 02:00")));
        return stamps;
    };
    // epoch (the default, tcpdump -tt)
    auto s = first_stamps("epoch");
    ASSERT_EQ(s.size(), 12u);
    EXPECT_EQ(s[0], "1700000000.000000000");
    EXPECT_EQ(s[1], "1700000000.000120000");
    EXPECT_EQ(s[7], "1700000001.000400000");
    EXPECT_EQ(message_lines(dump({}).out)[1].substr(0, 20), "1700000000.000120000");
    // absolute (UTC, tcpdump -tttt)
    s = first_stamps("absolute");
    EXPECT_EQ(s[0], "2023-11-14 22:13:20.000000000");
    EXPECT_EQ(s[7], "2023-11-14 22:13:21.000400000");
    // delta (since the previous line shown, tcpdump -ttt)
    s = first_stamps("delta");
    EXPECT_EQ(s[0], "0.000000000");
    EXPECT_EQ(s[1], "0.000120000");
    EXPECT_EQ(s[2], "0.000080000");
    EXPECT_EQ(s[7], "1.000000000");
    s = first_stamps("delta", {"--type", "status_report"});
    ASSERT_EQ(s.size(), 2u);
    EXPECT_EQ(s[0], "0.000000000");
    EXPECT_EQ(s[1], "1.000050000");
    // relative (since the first record, shown or not: tcpdump -ttttt)
    s = first_stamps("relative", {"--type", "status_report"});
    ASSERT_EQ(s.size(), 2u);
    EXPECT_EQ(s[0], "0.000350000");
    EXPECT_EQ(s[1], "1.000400000");
    // none (tcpdump -t): the line starts with the source MAC.
    const RunResult n = dump({"--time", "none"});
    ASSERT_EQ(n.exit_code, 0) << n.err;
    EXPECT_EQ(message_lines(n.out)[0].rfind("02:00:00:00:00:01 > 03:56:44:43:00:01 DISCOVERY_REQUEST", 0), 0u) << n.out;
    // JSON keeps epoch seconds whatever --time says.
    const RunResult j = dump({"--time", "delta", "--json"});
    ASSERT_EQ(j.exit_code, 0) << j.err;
    EXPECT_EQ(json_lines(j.out)[1]["ts"], "1700000000.000120000");
    // A bad mode is a usage error naming the allowed ones.
    const RunResult bad = dump({"--time", "local"});
    EXPECT_EQ(bad.exit_code, 2);
    EXPECT_NE((bad.out + bad.err).find("epoch"), std::string::npos) << bad.out << bad.err;
}

// DIAGNOSTICS (docs/protocol.md §5.6): the request by name, the reply's state, faults, owner and
// every counter by name, in text and in JSON.
TEST(DumpDiagnostics, RequestAndReplyByName) {
    using namespace proto;
    ProtocolConfig cfg;
    std::vector<Rec> recs;
    std::vector<std::uint8_t> buf(kEthMaxPayload);
    auto emit = [&](std::int64_t us, const MacAddress& src, const MacAddress& dst, const Encoded& e) {
        ASSERT_TRUE(e.ok());
        Rec r{kT0 + us * 1000, std::vector<std::uint8_t>(kEthMaxFrame, 0)};
        std::copy(buf.begin(), buf.begin() + static_cast<long>(e.length), r.bytes.begin() + kEthHeaderBytes);
        const Encoded fin = finish_eth_frame(r.bytes, EthHeader{dst, src, cfg.ethertype}, e.length);
        ASSERT_TRUE(fin.ok());
        r.bytes.resize(fin.length);
        recs.push_back(std::move(r));
    };
    const MacAddress tool{0x02, 0, 0, 0, 0, 0x09};
    emit(0, tool, kModule, encode_diagnostics_request(buf, {0xBEEF, 0, 1, {}}, Profile::compact16, kBroadcast));
    DiagnosticsReply d;
    d.state = ModuleState::fault;
    d.session = 0x4242;
    d.fault_bits = fault::cycle_watchdog;
    d.owner = kMaster;
    d.watchdog_periods = 50;
    d.counters[diag::frames] = 123;
    d.counters[diag::watchdog_trips] = 1;
    emit(80, kModule, tool, encode_diagnostics_reply(buf, {0xBEEF, 0x4242, 4 | kStatusFault, {}}, Profile::compact16, 3, d));
    const fs::path dir = fs::temp_directory_path() / ("vdc_dump_diag_" + std::to_string(::getpid()));
    fs::create_directories(dir);
    const std::string file = (dir / "diag.pcap").string();
    write_pcap_records(file, DLT_EN10MB, recs, [](const Rec& r) { return r.bytes; });

    const RunResult r = run_tool({VDC_DUMP_BIN, "-r", file});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto m = message_lines(r.out);
    ASSERT_EQ(m.size(), 2u) << r.out;
    EXPECT_NE(m[0].find("DIAGNOSTICS_REQUEST cycle 48879 addr 0xff"), std::string::npos) << m[0];
    EXPECT_NE(m[1].find("DIAGNOSTICS_REPLY cycle 48879 addr 0x03"), std::string::npos) << m[1];
    EXPECT_NE(m[1].find(" crc ok state fault faults cycle_watchdog session 0x4242 (ended) owner 020000000001 "
                        "watchdog 50 saturations 0 frames=123 crc_errors=0"),
              std::string::npos)
        << m[1];
    EXPECT_NE(m[1].find(" watchdog_trips=1 limit_trips=0 hardware_faults=0"), std::string::npos) << m[1];

    const RunResult j = run_tool({VDC_DUMP_BIN, "-r", file, "--json", "--type", "diagnostics_reply"});
    ASSERT_EQ(j.exit_code, 0) << j.err;
    const auto js = json_lines(j.out);
    ASSERT_EQ(js.size(), 1u) << j.out;
    EXPECT_EQ(js[0]["type"], "DIAGNOSTICS_REPLY");
    EXPECT_EQ(js[0]["body"]["state"], "fault");
    EXPECT_EQ(js[0]["body"]["faults"], "cycle_watchdog");
    EXPECT_EQ(js[0]["body"]["owned"], false);
    EXPECT_EQ(js[0]["body"]["counters"]["frames"], 123);
    EXPECT_EQ(js[0]["body"]["counters"]["watchdog_trips"], 1);
    fs::remove_all(dir);
}
