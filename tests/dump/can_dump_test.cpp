// vdc-dump on CAN captures (unit): the scenario of can_scenario.hpp, encoded by the protocol
// library and segmented by proto::can_segment, written as pcap with link types 227
// (DLT_CAN_SOCKETCAN), 113 (DLT_LINUX_SLL) and 276 (DLT_LINUX_SLL2) and as a candump -l log.
// vdc-dump reassembles and decodes them: values within half a quantisation step, exact
// summary counts and latencies, identity mismatches and segment errors counted where they
// happened, the same summary from every container, and exit 2 with file and line for a bad log.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <filesystem>
#include <fstream>
#include <random>

#include "can_scenario.hpp"
#include "run_tool.hpp"
#include "vdcbus/protocol/management.hpp"
#include "vdcbus/protocol/quantize.hpp"

namespace fs = std::filesystem;
using namespace vdc::dumptest;
using nlohmann::json;
using vdc::proto::CanMode;

namespace {

std::string hex_id(std::uint32_t id) {
    char b[16];
    std::snprintf(b, sizeof b, "0x%03x", id);
    return b;
}

class CanDump : public ::testing::Test {
protected:
    void SetUp() override {
        dir_ = fs::temp_directory_path() / ("vdc_can_dump_" + std::to_string(::getpid()) + "_" +
                                            ::testing::UnitTest::GetInstance()->current_test_info()->name());
        fs::create_directories(dir_);
    }
    void TearDown() override { fs::remove_all(dir_); }
    std::string path(const std::string& name) const { return (dir_ / name).string(); }
    RunResult dump(std::vector<std::string> args) {
        args.insert(args.begin(), VDC_DUMP_BIN);
        return run_tool(args);
    }
    json summary(const std::vector<std::string>& input) {
        std::vector<std::string> a = input;
        a.push_back("--summary");
        a.push_back("--json");
        const RunResult r = dump(a);
        EXPECT_EQ(r.exit_code, 0) << r.err;
        return r.exit_code == 0 ? json::parse(r.out) : json();
    }
    fs::path dir_;
};

CanFaults fd_faults() {
    CanFaults f;
    f.drop_a_reply_101_m2 = true;
    f.c_reply_102_m3_on_m1_id = true;
    return f;
}

CanFaults classic_faults() {
    CanFaults f;
    f.drop_mid_segment_c_103_m1 = true;
    f.drop_last_segment_a_102_m3 = true;
    return f;
}

// Every message of the fault-free FD capture, in order: identifier, type, cycle and the values.
TEST_F(CanDump, SocketcanFdMessagesDecodeToTheEncodedValues) {
    const auto frames = make_can_scenario(CanMode::fd);
    const std::string p = path("fd.pcap");
    write_can_pcap(p, frames, 227);
    const RunResult r = dump({"-r", p, "--json"});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto lines = json_lines(r.out);
    ASSERT_EQ(lines.size(), frames.size());  // compact16 on CAN FD: one frame per message
    const vdc::proto::WireScales sc;
    auto half = [](double scale, int code) { return 0.5 * scale / code + 1e-12; };
    int a = 0, c = 0, d = 0;
    for (std::size_t i = 0; i < frames.size(); ++i) {
        const CanFrameRec& f = frames[i];
        const json& j = lines[i];
        SCOPED_TRACE(j.dump());
        EXPECT_EQ(j["link"], "can");
        EXPECT_EQ(j["event"], "message");
        EXPECT_EQ(j["can_id"], hex_id(f.frame.id));
        EXPECT_EQ(j["can_node"], f.frame.id & 0x7F);
        EXPECT_EQ(j["fd"], true);
        EXPECT_EQ(j["brs"], true);
        EXPECT_EQ(j["segments"], 1);
        EXPECT_EQ(j["identity_ok"], true);
        EXPECT_EQ(j["crc_ok"], true);
        EXPECT_EQ(j["type_code"], static_cast<int>(f.type));
        EXPECT_EQ(j["cycle"], f.cycle);
        EXPECT_EQ(j["session"], 0x4321);
        using vdc::proto::MsgType;
        const json& p0 = j["packages"];
        switch (f.type) {
            case MsgType::a_reply:
                ++a;
                ASSERT_EQ(p0.size(), 1u);
                EXPECT_EQ(p0[0]["address"], f.module);
                EXPECT_NEAR(p0[0]["joint_position_rad"].get<double>(), f.value, half(sc.position, vdc::proto::kMaxCode24));
                break;
            case MsgType::c_reply:
                ++c;
                EXPECT_NEAR(p0[0]["required_net_force_N"][2].get<double>(), f.value, half(sc.force, vdc::proto::kMaxCode16));
                break;
            case MsgType::d:
                ++d;
                EXPECT_EQ(j["first"], f.module);  // one package per module on CAN
                EXPECT_EQ(j["count"], 1);
                EXPECT_NEAR(p0[0]["projection_torque_Nm"].get<double>(), f.value, half(sc.torque, vdc::proto::kMaxCode16));
                break;
            case MsgType::b:
                EXPECT_EQ(j["count"], 1);
                EXPECT_NEAR(p0[0]["required_joint_velocity_rad_s"].get<double>(), f.value,
                            half(sc.joint_velocity, vdc::proto::kMaxCode16));
                break;
            default: break;
        }
    }
    EXPECT_EQ(a, kCanCycles * kCanModules);
    EXPECT_EQ(c, kCanCycles * kCanModules);
    EXPECT_EQ(d, kCanCycles * kCanModules);
}

// The summary over the FD capture with a dropped A reply and a C reply on another module's
// identifier: cycles, comm time (A request -> the last of the per-module D messages), latencies,
// lost replies per module as on Ethernet, and the identity mismatch.
TEST_F(CanDump, FdSummaryCountsCyclesLossAndIdentity) {
    const auto frames = make_can_scenario(CanMode::fd, fd_faults());
    const std::string p = path("fd.pcap");
    write_can_pcap(p, frames, 227);
    const json s = summary({"-r", p});
    ASSERT_FALSE(s.is_null());
    EXPECT_EQ(s["link"], "can");
    EXPECT_EQ(s["frames"], 5 * 13 - 1);
    EXPECT_EQ(s["vdc_messages"], 5 * 13 - 1);
    EXPECT_EQ(s["cycles"], 5);
    EXPECT_EQ(s["complete_cycles"], 3);  // 200, 203, 204
    EXPECT_EQ(s["incomplete_cycles"], 2);
    // comm = 403 + 10 k us (the last D is module 3's): nearest-rank p50 the 3rd, max the 5th.
    EXPECT_DOUBLE_EQ(s["comm_us"]["p50"].get<double>(), 423.0);
    EXPECT_DOUBLE_EQ(s["comm_us"]["max"].get<double>(), 443.0);
    EXPECT_DOUBLE_EQ(s["comm_us"]["min"].get<double>(), 403.0);
    const json& m = s["modules"];
    ASSERT_EQ(m.size(), 3u);
    EXPECT_EQ(m["1"]["lost"], 0);
    EXPECT_EQ(m["2"]["lost"], 1);
    EXPECT_EQ(m["2"]["lost_a_reply"], 1);
    EXPECT_EQ(m["3"]["lost"], 1);
    EXPECT_EQ(m["3"]["lost_c_reply"], 1);  // its C reply came on module 1's identifier: dropped
    EXPECT_EQ(m["1"]["identity_mismatch"], 1);  // attributed to the identifier it came on
    EXPECT_EQ(m["3"]["identity_mismatch"], 0);
    EXPECT_EQ(s["lost_replies"], 2);
    EXPECT_EQ(s["can"]["identity_mismatch"], 1);
    EXPECT_EQ(s["can"]["messages"], 5 * 13 - 1);
    EXPECT_EQ(s["can"]["segment_errors"], 0);
    EXPECT_EQ(s["master"]["b_frames"], 15);
    EXPECT_EQ(s["master"]["d_frames"], 15);
    EXPECT_EQ(s["master"]["missing_b"], 0);
    EXPECT_EQ(s["master"]["missing_d"], 0);
    EXPECT_EQ(s["master"]["duplicate"], 0);  // one B and one D per module is not a duplicate
    // A reply latency 50 a + k, C reply latency (230 + 30 a + k) - (200 + 2 a) = 30 + 28 a + k.
    EXPECT_DOUBLE_EQ(m["1"]["reply_latency_us"]["p50"].get<double>(), 52.0);
    EXPECT_DOUBLE_EQ(m["2"]["reply_latency_us"]["p50"].get<double>(), 102.0);  // {100, 102, 103, 104}
    EXPECT_EQ(m["2"]["reply_latency_us"]["n"], 4);
    EXPECT_DOUBLE_EQ(m["1"]["c_reply_latency_us"]["p50"].get<double>(), 60.0);
    EXPECT_DOUBLE_EQ(m["3"]["c_reply_latency_us"]["max"].get<double>(), 118.0);
    EXPECT_EQ(m["3"]["c_reply_latency_us"]["n"], 4);
    ASSERT_EQ(s["per_cycle"].size(), 5u);
    EXPECT_EQ(s["per_cycle"][1]["lost_a_reply"], json::array({2}));
    EXPECT_EQ(s["per_cycle"][2]["lost_c_reply"], json::array({3}));
    EXPECT_DOUBLE_EQ(s["per_cycle"][4]["comm_us"].get<double>(), 443.0);

    // Per message: the liar is shown with the identifier its content belongs on.
    const RunResult r = dump({"-r", p, "--json"});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    int liars = 0;
    for (const json& j : json_lines(r.out)) {
        if (j["identity_ok"] == false) {
            ++liars;
            EXPECT_EQ(j["can_id"], "0x301");           // C_REPLY function 6, node 1
            EXPECT_EQ(j["expected_can_id"], "0x303");  // its header says module 3
            EXPECT_EQ(j["cycle"], kCanFirstCycle + 2);
        }
    }
    EXPECT_EQ(liars, 1);
    const RunResult t = dump({"-r", p});
    ASSERT_EQ(t.exit_code, 0) << t.err;
    EXPECT_NE(t.out.find("can 0x301 (C_REPLY, node 1, FD BRS) C_REPLY cycle 202"), std::string::npos) << t.out;
    EXPECT_NE(t.out.find("IDENTITY MISMATCH: its type and address belong on 0x303"), std::string::npos);
    const RunResult ts = dump({"-r", p, "--summary"});
    EXPECT_NE(ts.out.find("identity mismatch 1"), std::string::npos) << ts.out;
}

// Classic CAN: every message takes 4-8 frames (C reply: 34 bytes, 5 frames), interleaved between identifiers. A lost middle
// segment of module 1's C reply (cycle 203) and a lost last segment of module 3's A reply
// (cycle 202, found by its next A reply's index 0) each cost that one message.
TEST_F(CanDump, ClassicSegmentLossCostsOneMessageEach) {
    const auto frames = make_can_scenario(CanMode::classic, classic_faults());
    const std::string p = path("classic.pcap");
    write_can_pcap(p, frames, 227);
    const json s = summary({"-r", p});
    ASSERT_FALSE(s.is_null());
    EXPECT_EQ(s["frames"], frames.size());
    EXPECT_EQ(s["cycles"], 5);
    EXPECT_EQ(s["complete_cycles"], 3);  // 200, 201, 204
    const json& c = s["can"];
    EXPECT_EQ(c["messages"], 5 * 13 - 2);
    EXPECT_EQ(c["multi_segment_messages"], 5 * 13 - 2);
    EXPECT_EQ(c["segment_out_of_order"], 1);   // index 2 after index 0
    EXPECT_EQ(c["segment_without_start"], 2);  // indices 3 and 4 of the same 5-segment message
    EXPECT_EQ(c["lost_last_segment"], 1);
    EXPECT_EQ(c["segment_errors"], 4);
    EXPECT_EQ(c["messages_lost"], 2);
    EXPECT_EQ(c["unfinished_at_end"], 0);
    EXPECT_EQ(c["identity_mismatch"], 0);
    const json& m = s["modules"];
    EXPECT_EQ(m["1"]["lost_c_reply"], 1);
    EXPECT_EQ(m["1"]["lost_a_reply"], 0);
    EXPECT_EQ(m["1"]["segment_errors"], 3);
    EXPECT_EQ(m["1"]["messages_lost_in_segments"], 1);
    EXPECT_EQ(m["3"]["lost_a_reply"], 1);
    EXPECT_EQ(m["3"]["messages_lost_in_segments"], 1);
    EXPECT_EQ(m["2"]["lost"], 0);
    EXPECT_EQ(m["2"]["segment_errors"], 0);
    EXPECT_EQ(s["per_cycle"][3]["lost_c_reply"], json::array({1}));
    EXPECT_EQ(s["per_cycle"][2]["lost_a_reply"], json::array({3}));
    // Message times are their last segment's: comm = (403 + 10 k + 3) - 3 us, as on FD.
    EXPECT_DOUBLE_EQ(s["comm_us"]["p50"].get<double>(), 423.0);

    const RunResult r = dump({"-r", p, "--json"});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    int ooo = 0, lost_last = 0, segmented = 0;
    for (const json& j : json_lines(r.out)) {
        if (j["event"] == "message" && j["segments"].get<int>() > 1) ++segmented;
        if (j["error"] == "segment_out_of_order") {
            ++ooo;
            EXPECT_EQ(j["can_id"], "0x301");
            EXPECT_EQ(j["segment_index"], 2);
            EXPECT_EQ(j["message_lost"], true);
        }
        if (j["error"] == "lost_last_segment") {
            ++lost_last;
            EXPECT_EQ(j["can_id"], "0x283");  // A_REPLY function 5, node 3
            EXPECT_EQ(j["segments"], 3);      // what had arrived of it
        }
    }
    EXPECT_EQ(ooo, 1);
    EXPECT_EQ(lost_last, 1);
    EXPECT_EQ(segmented, 5 * 13 - 2);
    const RunResult t = dump({"-r", p});
    EXPECT_NE(t.out.find("SEGMENT ERROR segment_out_of_order at index 2: message lost"), std::string::npos) << t.out;

    // The capture ending inside a message: reported, not counted lost (the capture cut it).
    std::vector<CanFrameRec> cut(frames.begin(), frames.end() - 1);
    const std::string pc = path("cut.pcap");
    write_can_pcap(pc, cut, 227);
    const json sc = summary({"-r", pc});
    EXPECT_EQ(sc["can"]["unfinished_at_end"], 1);
    EXPECT_EQ(sc["can"]["messages_lost"], 2);
    EXPECT_EQ(sc["lost_replies"], s["lost_replies"]);
    EXPECT_EQ(sc["per_cycle"][4]["cut_by_capture_end"], true);
}

// The same frames in every container give the same summary: DLT_LINUX_SLL (host-order can_id
// after the cooked header, protocol 0x000C/0x000D), DLT_LINUX_SLL2, a candump -l log, and the
// DLT_CAN_SOCKETCAN pcap vdc-dump -w writes from that log.
TEST_F(CanDump, EveryContainerGivesTheSameSummary) {
    for (CanMode mode : {CanMode::fd, CanMode::classic}) {
        const auto frames = make_can_scenario(mode, mode == CanMode::fd ? fd_faults() : classic_faults());
        const std::string p227 = path("s227.pcap"), p113 = path("s113.pcap"), p276 = path("s276.pcap"),
                          log = path("s.log"), back = path("back.pcap");
        write_can_pcap(p227, frames, 227);
        write_can_pcap(p113, frames, 113);
        write_can_pcap(p276, frames, 276);
        write_candump(log, frames);
        const json ref = summary({"-r", p227});
        ASSERT_FALSE(ref.is_null());
        EXPECT_EQ(ref["cycles"], 5);
        EXPECT_EQ(summary({"-r", p113}), ref) << "DLT_LINUX_SLL";
        EXPECT_EQ(summary({"-r", p276}), ref) << "DLT_LINUX_SLL2";
        EXPECT_EQ(summary({"--candump", log, "-w", back}), ref) << "candump log";
        EXPECT_EQ(summary({"-r", back}), ref) << "pcap written from the candump log";
        // Per message too: same identifiers, values and timestamps (the log keeps microseconds).
        const RunResult a = dump({"-r", p113, "--json"}), b = dump({"--candump", log, "--json"});
        ASSERT_EQ(a.exit_code, 0) << a.err;
        ASSERT_EQ(b.exit_code, 0) << b.err;
        EXPECT_EQ(a.out, b.out);
    }
}

// A message longer than one FD frame (DISCOVERY_REPLY, 112 bytes: 2 segments), and traffic that
// is not vdcbus (extended, remote and error frames, function 9) between the segments.
TEST_F(CanDump, SegmentedFdMessageAndOtherTraffic) {
    using namespace vdc::proto;
    std::vector<std::uint8_t> buf(1024);
    DiscoveryReply d;
    const std::string name = "wrist-module-2";
    std::copy(name.begin(), name.end(), d.name.begin());
    d.descriptor_length = 4321;
    const Encoded e = encode_discovery_reply(buf, MessageContext{7, 0, 0, {}}, Profile::compact16, 2, d);
    ASSERT_TRUE(e.ok());
    std::vector<CanFrame> seg(kMaxSegments);
    const Encoded s = can_segment(std::span(buf).first(e.length), can_id(CanFunction::mgmt_reply, 2), CanMode::fd, seg);
    ASSERT_TRUE(s.ok());
    ASSERT_EQ(s.length, 2u);
    std::vector<CanFrameRec> frames;
    auto add = [&](std::int64_t ts, const CanFrame& f, std::uint32_t raw) {
        CanFrameRec r;
        r.ts_ns = ts;
        r.frame = f;
        r.raw_id = raw;
        frames.push_back(r);
    };
    CanFrame other;
    other.len = 8;
    other.flags = 0;
    add(kCanT0, seg[0], seg[0].id);
    add(kCanT0 + 1000, other, 0x80000000u | 0x12345u);  // extended
    add(kCanT0 + 2000, other, 0x40000000u | 0x105u);    // remote
    add(kCanT0 + 3000, other, 0x20000004u);             // error frame
    add(kCanT0 + 4000, other, (9u << 7) | 1u);          // function 9: not the protocol's
    add(kCanT0 + 5000, seg[1], seg[1].id);
    const std::string p = path("seg.pcap");
    write_can_pcap(p, frames, 227);
    const RunResult r = dump({"-r", p, "--json"});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto lines = json_lines(r.out);
    ASSERT_EQ(lines.size(), 1u) << r.out;  // other traffic is left out of JSON
    const json& j = lines[0];
    EXPECT_EQ(j["type"], "DISCOVERY_REPLY");
    EXPECT_EQ(j["can_id"], "0x402");
    EXPECT_EQ(j["segments"], 2);
    EXPECT_EQ(j["first_segment_ts"], "1702745000.000000000");
    EXPECT_EQ(j["ts"], "1702745000.000005000");  // a message's time is its last segment's
    EXPECT_EQ(j["identity_ok"], true);
    EXPECT_EQ(j["body"]["name"], name);
    EXPECT_EQ(j["body"]["descriptor_length"], 4321);
    const json sm = summary({"-r", p});
    EXPECT_EQ(sm["frames"], 6);
    EXPECT_EQ(sm["other_frames"], 4);
    EXPECT_EQ(sm["can"]["not_vdc_frames"], 4);
    EXPECT_EQ(sm["management_messages"], 1);
    const RunResult t = dump({"-r", p});
    EXPECT_NE(t.out.find("can 0x00012345 extended frame, not vdc"), std::string::npos) << t.out;
    EXPECT_NE(t.out.find("remote frame, not vdc"), std::string::npos);
    EXPECT_NE(t.out.find("error frame, not vdc"), std::string::npos);
    EXPECT_NE(t.out.find("(MGMT_REPLY, node 2, 2 segments, FD BRS) DISCOVERY_REPLY"), std::string::npos);
}

// 32 identifiers with an unfinished message fill every reassembly slot; the next message is
// still reassembled: the stale ones are dropped (each a lost_last_segment), not the new one.
TEST_F(CanDump, FullReassemblySlotsAreFreed) {
    using namespace vdc::proto;
    std::vector<CanFrameRec> frames;
    CanFrameRec r;
    r.frame.len = 8;
    r.frame.data = {0x00, 1, 2, 3, 4, 5, 6, 7};  // index 0, not LAST
    for (std::uint8_t node = 1; node <= CanReassembler::kSlots; ++node) {
        r.ts_ns = kCanT0 + node * 1000;
        r.frame.id = r.raw_id = can_id(CanFunction::a_reply, node);
        frames.push_back(r);
    }
    std::vector<std::uint8_t> buf(256);
    vdc::CommA a;
    a.joint_position = -0.5;
    const Encoded e = encode_a_reply(buf, ProtocolConfig{}, MessageContext{9, 1, 2, {}}, 40, kPkgEnabled, a);
    ASSERT_TRUE(e.ok());
    std::vector<CanFrame> seg(kMaxSegments);
    const Encoded s = can_segment(std::span(buf).first(e.length), can_id(CanFunction::a_reply, 40), CanMode::classic, seg);
    ASSERT_TRUE(s.ok());
    for (std::size_t i = 0; i < s.length; ++i) {
        r.ts_ns = kCanT0 + 100'000 + static_cast<std::int64_t>(i) * 1000;
        r.frame = seg[i];
        r.raw_id = seg[i].id;
        frames.push_back(r);
    }
    const std::string p = path("slots.pcap");
    write_can_pcap(p, frames, 227);
    const json sm = summary({"-r", p});
    EXPECT_EQ(sm["can"]["messages"], 1);
    EXPECT_EQ(sm["can"]["lost_last_segment"], CanReassembler::kSlots);
    EXPECT_EQ(sm["can"]["no_slot"], 0);
    EXPECT_EQ(sm["can"]["messages_lost"], CanReassembler::kSlots);
    const RunResult j = dump({"-r", p, "--json"});
    ASSERT_EQ(j.exit_code, 0) << j.err;
    const auto lines = json_lines(j.out);
    ASSERT_FALSE(lines.empty());
    EXPECT_EQ(lines.back()["type"], "A_REPLY");
    EXPECT_NEAR(lines.back()["packages"][0]["joint_position_rad"].get<double>(), -0.5, 1e-6);
}

// candump lines as can-utils writes them, including separators, the FD flags digit, remote
// frames, the _X DLC suffix and the direction marker; a bad line is exit 2 with file and line.
TEST_F(CanDump, CandumpLogFormatAndBadLines) {
    const std::string ok = path("ok.log");
    std::ofstream(ok) << "(1702745000.000001) vcan0 123#DEADBEEF\n"
                         "\n"
                         "(1702745000.000002)  can1 12345678#00.11.22\n"
                         "(1702745000.000003) vcan0 123#R\n"
                         "(1702745000.000004) vcan0 123#R5\n"
                         "(1702745000.000005) vcan0 123##1\n"
                         "(1702745000.000006) vcan0 123#0011223344556677_9\n"
                         "(1702745000.000007) vcan0 7FF#01 R\n"
                         "(1702745000.0000080) vcan0 123##3" + std::string(128, 'A') + "\n";
    const RunResult r = dump({"--candump", ok, "--summary", "--json"});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const json s = json::parse(r.out);
    EXPECT_EQ(s["frames"], 8);
    EXPECT_EQ(s["can"]["not_vdc_frames"], 4);  // extended, 2 remote, function 15 (0x7FF)
    // 123#DE..: index 0x5E with nothing before it; 123##1: no data; 123##3AA..: index 0x2A where
    // 123#00.. (index 0) started a message.
    EXPECT_EQ(s["can"]["segment_errors"], 3);
    EXPECT_EQ(s["can"]["segment_without_start"], 1);
    EXPECT_EQ(s["can"]["empty_frames"], 1);
    EXPECT_EQ(s["can"]["segment_out_of_order"], 1);

    struct Bad {
        std::string line, expect;
    };
    const std::vector<Bad> bad{
        {"1702745000.000003 vcan0 123#00", "timestamp"},
        {"(1702745000.000003) vcan0 12#00", "3 (11-bit) or 8 (29-bit) hex digits"},
        {"(1702745000.000003) vcan0 12G#00", "not hexadecimal"},
        {"(1702745000.000003) vcan0 123#0", "pairs of hex digits"},
        {"(1702745000.000003) vcan0 123#001122334455667788", "more than 8 data bytes"},
        {"(1702745000.000003) vcan0 123##", "flags digit"},
        {"(1702745000.000003) vcan0 123#00 extra", "after the frame"},
        {"(1702745000.000003) vcan0", "fields"},
        {"(1702745000.000003) vcan0 923#00", "beyond 7FF"},
    };
    for (const Bad& b : bad) {
        const std::string p = path("bad.log");
        std::ofstream(p) << "(1702745000.000001) vcan0 123#80\n(1702745000.000002) vcan0 123#80\n" << b.line << "\n";
        const RunResult br = dump({"--candump", p, "--summary"});
        EXPECT_EQ(br.signal, 0) << b.line;
        EXPECT_EQ(br.exit_code, 2) << b.line;
        EXPECT_NE(br.err.find("bad.log:3: "), std::string::npos) << b.line << "\n" << br.err;
        EXPECT_NE(br.err.find(b.expect), std::string::npos) << b.line << "\n" << br.err;
    }
    EXPECT_EQ(dump({"--candump", path("missing.log")}).exit_code, 2);
    EXPECT_EQ(dump({"--candump", dir_.string()}).exit_code, 2);
    const std::string pcap = path("x.pcap");
    write_can_pcap(pcap, make_can_scenario(CanMode::fd), 227);
    const RunResult notlog = dump({"--candump", pcap});
    EXPECT_EQ(notlog.exit_code, 2);
    EXPECT_NE(notlog.err.find("x.pcap:1: "), std::string::npos) << notlog.err;
    EXPECT_EQ(dump({"--candump", ok, "-r", pcap}).exit_code, 2);  // one source
}

// Damaged CAN captures end with 0 or 2, never a signal: random bit flips in a classic capture
// (headers, identifiers, segment headers, message bytes).
TEST_F(CanDump, BitFlippedCanCapturesNeverCrash) {
    const std::string good = path("good.pcap");
    write_can_pcap(good, make_can_scenario(CanMode::classic, classic_faults()), 227);
    const std::string raw = slurp(good);
    std::mt19937 rng(4242);
    for (int trial = 0; trial < 30; ++trial) {
        std::string s = raw;
        for (int k = 0; k < 1 + trial % 10; ++k) {
            const std::size_t at = std::uniform_int_distribution<std::size_t>(24, s.size() - 1)(rng);
            s[at] = static_cast<char>(s[at] ^ (1 << (rng() % 8)));
        }
        const std::string p = path("flip.pcap");
        std::ofstream(p, std::ios::binary) << s;
        for (auto mode : {std::vector<std::string>{"--json"}, {"--summary", "--json"}, {}}) {
            std::vector<std::string> a{"-r", p};
            a.insert(a.end(), mode.begin(), mode.end());
            const RunResult r = dump(a);
            EXPECT_EQ(r.signal, 0) << "trial " << trial;
            EXPECT_TRUE(r.exit_code == 0 || r.exit_code == 2) << "trial " << trial << ": " << r.err;
        }
    }
}

}  // namespace
