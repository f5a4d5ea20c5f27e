// vdc-dump on synthetic captures written with libpcap from frames the protocol library
// encoded: exact summary counts and latencies, per-message values within half a
// quantisation step, and clean exits (0 or 2, never a signal) on damaged captures.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>

#include "run_tool.hpp"
#include "scenario.hpp"
#include "vdcbus/protocol/crc32c.hpp"
#include "vdcbus/protocol/management.hpp"
#include "vdcbus/protocol/quantize.hpp"
#include "vdcbus/robot/robot_file.hpp"

namespace fs = std::filesystem;
using namespace vdc::dumptest;
using nlohmann::json;

namespace {

class DumpCli : public ::testing::Test {
protected:
    void SetUp() override {
        dir_ = fs::temp_directory_path() / ("vdc_dump_" + std::to_string(::getpid()) + "_" +
                                            ::testing::UnitTest::GetInstance()->current_test_info()->name());
        fs::create_directories(dir_);
        frames_ = make_scenario();
        good_ = (dir_ / "good.pcap").string();
        write_pcap(good_, frames_);
    }
    void TearDown() override { fs::remove_all(dir_); }
    RunResult dump(std::vector<std::string> args) {
        args.insert(args.begin(), VDC_DUMP_BIN);
        return run_tool(args);
    }
    // A damaged input must end with 0 or 2 and a message, never a signal (crash/abort).
    void expect_clean(const std::vector<std::string>& args, const std::string& what) {
        const RunResult r = dump(args);
        EXPECT_EQ(r.signal, 0) << what << ": killed by signal " << r.signal << "\n" << r.err;
        EXPECT_TRUE(r.exit_code == 0 || r.exit_code == 2) << what << ": exit " << r.exit_code << "\n" << r.err;
    }
    fs::path dir_;
    std::string good_;
    std::vector<Frame> frames_;
};

TEST_F(DumpCli, SummaryCountsMatchTheScenarioExactly) {
    const RunResult r = dump({"-r", good_, "--summary", "--json"});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const json s = json::parse(r.out);
    EXPECT_EQ(s["frames"], 46);  // 5 × 9, − 1 lost, + 1 duplicate, + 1 stale
    EXPECT_EQ(s["cycles"], 5);
    EXPECT_EQ(s["complete_cycles"], 3);  // 100, 102, 104 (101 lost a reply, 103 a corrupt one)
    EXPECT_EQ(s["incomplete_cycles"], 2);
    // Timestamps are exact nanoseconds, so the microsecond statistics are exact (to printing).
    // comm = 400 + 10 k us for k = 0..4: nearest-rank p50 is the 3rd, p99 the 5th.
    EXPECT_DOUBLE_EQ(s["comm_us"]["p50"].get<double>(), 420.0);
    EXPECT_DOUBLE_EQ(s["comm_us"]["p99"].get<double>(), 440.0);
    EXPECT_DOUBLE_EQ(s["comm_us"]["max"].get<double>(), 440.0);
    const json& m = s["modules"];
    ASSERT_EQ(m.size(), 3u);
    EXPECT_EQ(m["1"]["lost"], 1);  // its corrupt A reply of cycle 103 never reached the master intact
    EXPECT_EQ(m["1"]["crc_errors"], 1);
    EXPECT_EQ(m["1"]["duplicate"], 0);
    EXPECT_EQ(m["1"]["out_of_order"], 0);
    EXPECT_EQ(m["2"]["lost"], 1);
    EXPECT_EQ(m["2"]["lost_a_reply"], 1);
    EXPECT_EQ(m["2"]["crc_errors"], 0);
    EXPECT_EQ(m["2"]["out_of_order"], 1);  // cycle 103's C reply seen during cycle 104
    EXPECT_EQ(m["3"]["lost"], 0);
    EXPECT_EQ(m["3"]["duplicate"], 1);
    EXPECT_EQ(m["3"]["saturated_packages"], 1);
    // A reply latency 50·a + k us over the cycles whose reply arrived intact.
    EXPECT_DOUBLE_EQ(m["1"]["reply_latency_us"]["p50"].get<double>(), 51.0);  // {50,51,52,54}
    EXPECT_DOUBLE_EQ(m["1"]["reply_latency_us"]["max"].get<double>(), 54.0);
    EXPECT_DOUBLE_EQ(m["2"]["reply_latency_us"]["p50"].get<double>(), 102.0);  // {100,102,103,104}
    EXPECT_DOUBLE_EQ(m["3"]["reply_latency_us"]["p50"].get<double>(), 152.0);  // {150..154}
    EXPECT_DOUBLE_EQ(m["3"]["reply_latency_us"]["p99"].get<double>(), 154.0);
    EXPECT_EQ(m["3"]["reply_latency_us"]["n"], 5);
    // C reply − B frame: 30·a + k.
    EXPECT_DOUBLE_EQ(m["1"]["c_reply_latency_us"]["p50"].get<double>(), 32.0);
    EXPECT_DOUBLE_EQ(m["2"]["c_reply_latency_us"]["max"].get<double>(), 64.0);
    // No deadlines given: nothing is judged by time.
    EXPECT_EQ(s["near_deadline_replies"], 0);
    // With deadlines, replies whose phase ended (B at 200 us, D at 400 + 10 k) later than
    // A request + deadline − margin are near_deadline. A 120 / C 290, margin 40: every used
    // reply (module 1: 4 A + 5 C, module 2: 4 + 5, module 3: 5 + 5); nothing becomes lost.
    const RunResult rd = dump({"-r", good_, "--summary", "--json", "--a-deadline-us", "120", "--c-deadline-us", "290",
                               "--margin-us", "40"});
    ASSERT_EQ(rd.exit_code, 0) << rd.err;
    const json sd = json::parse(rd.out);
    EXPECT_EQ(sd["modules"]["1"]["near_deadline"], 9);
    EXPECT_EQ(sd["modules"]["2"]["near_deadline"], 9);
    EXPECT_EQ(sd["modules"]["3"]["near_deadline"], 10);
    EXPECT_EQ(sd["lost_replies"], s["lost_replies"]);
    // A 350 / C 800 (the master's defaults at 1 kHz), margin 50: B at 200 < 300 and D at
    // ≤ 440 < 750, so no phase ended near a deadline.
    const RunResult rn = dump({"-r", good_, "--summary", "--json", "--a-deadline-us", "350", "--c-deadline-us", "800"});
    ASSERT_EQ(rn.exit_code, 0) << rn.err;
    EXPECT_EQ(json::parse(rn.out)["near_deadline_replies"], 0);
    EXPECT_EQ(s["master"]["a_requests"], 5);
    EXPECT_EQ(s["master"]["missing_b"], 0);
    EXPECT_EQ(s["master"]["missing_d"], 0);
    ASSERT_EQ(s["per_cycle"].size(), 5u);
    EXPECT_EQ(s["per_cycle"][1]["lost_a_reply"], json::array({2}));
    EXPECT_DOUBLE_EQ(s["per_cycle"][2]["comm_us"].get<double>(), 420.0);
}

TEST_F(DumpCli, TextSummaryHasHistogramAndTotals) {
    const RunResult r = dump({"-r", good_, "--summary"});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_NE(r.out.find("5 cycles: 3 complete, 2 incomplete"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("communication time histogram"), std::string::npos);
    EXPECT_NE(r.out.find("m2 A LOST"), std::string::npos);
}

// Per message: every value equals the encoded one within half a quantisation step
// (docs/protocol.md 4.2: the decoded value is within step/2 of any in-range input); the
// saturated torque decodes to the full scale with the SATURATED bits set.
TEST_F(DumpCli, PerMessageJsonValuesMatchTheEncodedOnes) {
    const RunResult r = dump({"-r", good_, "--json"});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto lines = json_lines(r.out);
    ASSERT_EQ(lines.size(), frames_.size());
    const vdc::proto::WireScales sc;
    using vdc::proto::kMaxCode16;
    using vdc::proto::kMaxCode24;
    auto half = [](double scale, int code) { return 0.5 * scale / code + 1e-12; };
    auto near_vec = [&](const json& a, const double* v, double tol, const std::string& what) {
        ASSERT_EQ(a.size(), 3u) << what;
        for (int i = 0; i < 3; ++i) EXPECT_NEAR(a[i].get<double>(), v[i], tol) << what << "[" << i << "]";
    };
    int crc_bad = 0;
    for (std::size_t i = 0; i < frames_.size(); ++i) {
        const Frame& f = frames_[i];
        const json& j = lines[i];
        EXPECT_EQ(j["cycle"], f.cycle);
        EXPECT_EQ(j["address"], f.address);
        EXPECT_EQ(j["type_code"], static_cast<int>(f.type));
        EXPECT_EQ(j["profile"], "compact16");
        EXPECT_EQ(j["session"], 0x1234);
        if (f.corrupt) {
            ++crc_bad;
            EXPECT_EQ(j["crc_ok"], false);
            EXPECT_EQ(j["error"], "bad_crc");
            continue;
        }
        EXPECT_EQ(j["crc_ok"], true);
        EXPECT_TRUE(j["error"].is_null());
        const json& p = j["packages"];
        switch (f.type) {
            case vdc::proto::MsgType::a_request:
                EXPECT_EQ(j["first"], 1);
                EXPECT_EQ(j["count"], 3);
                break;
            case vdc::proto::MsgType::a_reply:
                ASSERT_EQ(p.size(), 1u);
                EXPECT_NEAR(p[0]["joint_position_rad"].get<double>(), f.a[0].joint_position, half(sc.position, kMaxCode24));
                EXPECT_EQ(p[0]["enabled"], true);
                break;
            case vdc::proto::MsgType::b:
                ASSERT_EQ(p.size(), 3u);
                for (int a = 0; a < 3; ++a) {
                    const auto& v = f.b[a];
                    near_vec(p[a]["velocity_linear_m_s"], v.velocity.data(), half(sc.linear_velocity, kMaxCode16), "v");
                    near_vec(p[a]["velocity_angular_rad_s"], v.velocity.data() + 3, half(sc.angular_velocity, kMaxCode16), "w");
                    near_vec(p[a]["required_velocity_linear_m_s"], v.required_velocity.data(),
                             half(sc.linear_velocity, kMaxCode16), "v_r");
                    near_vec(p[a]["required_velocity_angular_rad_s"], v.required_velocity.data() + 3,
                             half(sc.angular_velocity, kMaxCode16), "w_r");
                    EXPECT_NEAR(p[a]["required_joint_velocity_rad_s"].get<double>(), v.required_joint_velocity,
                                half(sc.joint_velocity, kMaxCode16));
                    near_vec(p[a]["gravity_up_m_s2"], v.gravity_up.data(), half(sc.gravity, kMaxCode16), "g");
                }
                break;
            case vdc::proto::MsgType::c_reply:
                ASSERT_EQ(p.size(), 1u);
                near_vec(p[0]["required_net_force_N"], f.c[0].required_net_force.data(), half(sc.force, kMaxCode16), "f");
                near_vec(p[0]["required_net_moment_Nm"], f.c[0].required_net_force.data() + 3, half(sc.moment, kMaxCode16),
                         "m");
                break;
            case vdc::proto::MsgType::d:
                ASSERT_EQ(p.size(), 3u);
                for (int a = 0; a < 3; ++a) {
                    const double sent = f.d[a].projection_torque;
                    if (std::abs(sent) > sc.torque) {  // saturates at full scale, flagged
                        EXPECT_DOUBLE_EQ(p[a]["projection_torque_Nm"].get<double>(), sc.torque);
                        EXPECT_EQ(p[a]["saturated"], true);
                        EXPECT_EQ(j["status_bits"]["saturated"], true);
                    } else {
                        EXPECT_NEAR(p[a]["projection_torque_Nm"].get<double>(), sent, half(sc.torque, kMaxCode16));
                    }
                }
                break;
            default: ADD_FAILURE() << "unexpected type";
        }
    }
    EXPECT_EQ(crc_bad, 1);
}

TEST_F(DumpCli, TextOutputNamesUnits) {
    const RunResult r = dump({"-r", good_, "-c", "9"});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_NE(r.out.find("rad"), std::string::npos);
    EXPECT_NE(r.out.find(" N*m"), std::string::npos);
    EXPECT_NE(r.out.find("A_REQUEST cycle 100"), std::string::npos);
}

TEST_F(DumpCli, WriteCopiesWhatItRead) {
    const std::string copy = (dir_ / "copy.pcap").string();
    const RunResult r = dump({"-r", good_, "-w", copy, "--summary", "--json"});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const RunResult r2 = dump({"-r", copy, "--summary", "--json"});
    ASSERT_EQ(r2.exit_code, 0) << r2.err;
    EXPECT_EQ(json::parse(r.out), json::parse(r2.out));
}

TEST_F(DumpCli, RobotFileScalesAreUsed) {
    // A robot file with torque full scale 200 N·m: decoding the default-scale capture with it
    // doubles every D value (same codes, twice the scale) — proof the file's scales are used.
    vdc::RobotDescription robot = vdc::load_robot_file(std::string(VDCBUS_SOURCE_DIR) + "/robots/demo6.yaml");
    robot.protocol.scales = vdc::proto::WireScales{};
    robot.protocol.scales.torque = 200.0;
    const std::string path = (dir_ / "r.yaml").string();
    std::ofstream(path) << vdc::robot_to_yaml(robot);
    const RunResult r = dump({"-r", good_, "--json", "--robot", path});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    for (const json& j : json_lines(r.out)) {
        if (j["type"] != "D" || j["cycle"] != kFirstCycle) continue;
        EXPECT_NEAR(j["packages"][0]["projection_torque_Nm"].get<double>(), 5.0, 200.0 / 32767);  // 2 × 2.5
    }
    const RunResult bad = dump({"-r", good_, "--robot", (dir_ / "missing.yaml").string()});
    EXPECT_EQ(bad.exit_code, 2);
    EXPECT_NE(bad.err.find("missing.yaml"), std::string::npos) << bad.err;
}

TEST_F(DumpCli, WrongLinkTypeIsRejectedCleanly) {
    const std::string raw = (dir_ / "raw.pcap").string();
    write_pcap(raw, frames_, DLT_RAW);
    const RunResult r = dump({"-r", raw});
    EXPECT_EQ(r.signal, 0);
    EXPECT_EQ(r.exit_code, 2);
    EXPECT_NE(r.err.find("not Ethernet"), std::string::npos) << r.err;
}

TEST_F(DumpCli, TruncatedFileEndsWithAMessage) {
    const auto size = fs::file_size(good_);
    for (std::uintmax_t cut : {std::uintmax_t{10}, std::uintmax_t{24 + 8}, size / 2, size - 3}) {
        const std::string t = (dir_ / ("cut" + std::to_string(cut) + ".pcap")).string();
        fs::copy_file(good_, t, fs::copy_options::overwrite_existing);
        fs::resize_file(t, cut);
        for (auto mode : {std::vector<std::string>{}, {"--json"}, {"--summary"}, {"--summary", "--json"}}) {
            std::vector<std::string> args{"-r", t};
            args.insert(args.end(), mode.begin(), mode.end());
            const RunResult r = dump(args);
            EXPECT_EQ(r.signal, 0) << cut;
            EXPECT_EQ(r.exit_code, 2) << "cut at " << cut << ": " << r.err;
            EXPECT_FALSE(r.err.empty());
        }
    }
}

TEST_F(DumpCli, NotACaptureFile) {
    const std::string g = (dir_ / "garbage.pcap").string();
    std::ofstream(g) << "this is not a capture file at all, just some text\n";
    const RunResult r = dump({"-r", g});
    EXPECT_EQ(r.exit_code, 2);
    EXPECT_NE(r.err.find("garbage.pcap"), std::string::npos) << r.err;
    EXPECT_EQ(dump({"-r", (dir_ / "nope.pcap").string()}).exit_code, 2);
    EXPECT_EQ(dump({"--bogus"}).exit_code, 2);
    EXPECT_EQ(dump({}).exit_code, 2);
    EXPECT_EQ(dump({"-r", good_, "--ethertype", "12"}).exit_code, 2);
}

TEST_F(DumpCli, BitFlippedCapturesNeverCrash) {
    std::mt19937 rng(12345);
    const std::string raw = slurp(good_);
    for (int trial = 0; trial < 40; ++trial) {
        std::string s = raw;
        const int flips = 1 + trial % 8;
        for (int k = 0; k < flips; ++k) {
            const std::size_t at = std::uniform_int_distribution<std::size_t>(0, s.size() - 1)(rng);
            s[at] = static_cast<char>(s[at] ^ (1 << (rng() % 8)));
        }
        const std::string p = (dir_ / "flip.pcap").string();
        std::ofstream(p, std::ios::binary) << s;
        expect_clean({"-r", p, "--json"}, "flip trial " + std::to_string(trial));
        expect_clean({"-r", p, "--summary", "--json"}, "flip trial " + std::to_string(trial));
        expect_clean({"-r", p}, "flip trial " + std::to_string(trial));
    }
}

// Frames that are vdc by EtherType but not valid messages: random bytes, runts, a header
// claiming more payload than the frame has, and a self-consistent message (valid CRC) whose
// payload length is wrong for its type — each reported with its reason.
TEST_F(DumpCli, GarbagePayloadsAreReportedWithAReason) {
    std::vector<Frame> g;
    std::mt19937 rng(7);
    const Frame& tmpl = frames_.front();  // the first A request
    for (int i = 0; i < 30; ++i) {
        Frame f = tmpl;
        f.ts_ns += i;
        f.bytes.resize(14 + rng() % 80);
        for (std::size_t k = 14; k < f.bytes.size(); ++k) f.bytes[k] = static_cast<std::uint8_t>(rng());
        if (i % 3 == 0 && f.bytes.size() > 14) f.bytes[14] = 1;  // version 1: deeper into the decoder
        g.push_back(f);
    }
    Frame runt = tmpl;
    runt.bytes.resize(9);
    g.push_back(runt);
    Frame longer = tmpl;
    longer.bytes[14 + 12] = 0x05;  // payload_length 0x05xx: past the frame's end
    g.push_back(longer);
    Frame badlen = tmpl;  // A_REQUEST with payload_length 3 and a matching CRC
    badlen.bytes.resize(14 + 16 + 3 + 4);
    badlen.bytes[14 + 13] = 3;
    badlen.bytes[14 + 18] = 0;
    const auto crc = vdc::proto::crc32c(std::span<const std::uint8_t>(badlen.bytes).subspan(14, 19));
    for (int k = 0; k < 4; ++k) badlen.bytes[14 + 19 + k] = static_cast<std::uint8_t>(crc >> (24 - 8 * k));
    g.push_back(badlen);
    const std::string p = (dir_ / "garbage_frames.pcap").string();
    write_pcap(p, g);
    const RunResult r = dump({"-r", p, "--json"});
    ASSERT_EQ(r.signal, 0);
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto lines = json_lines(r.out);
    ASSERT_EQ(lines.size(), g.size());
    for (const json& j : lines) EXPECT_FALSE(j["error"].is_null()) << j.dump();
    EXPECT_EQ(lines[30]["error"], "short_buffer");
    EXPECT_EQ(lines[31]["error"], "short_buffer");
    EXPECT_EQ(lines[32]["error"], "bad_length");
    EXPECT_EQ(lines[32]["crc_ok"], true);
    expect_clean({"-r", p, "--summary", "--json"}, "garbage summary");
    expect_clean({"-r", p}, "garbage text");
}

// The master's view of loss: a reply captured after the master's next phase frame (A reply
// after B, C reply after D) came too late to be used, and replies after a STATE_COMMAND that
// stopped the arm in the newest cycle are lost, that cycle is not "cut by the capture end".
TEST_F(DumpCli, LateRepliesAndAMasterStopCountAsLost) {
    using namespace vdc::proto;
    const ProtocolConfig cfg;
    std::vector<Frame> fr;
    std::vector<std::uint8_t> buf(kEthMaxPayload);
    auto add = [&](std::int64_t ts, const Encoded& e) {
        ASSERT_TRUE(e.ok());
        Frame f;
        f.ts_ns = ts;
        f.bytes.assign(kEthMaxFrame, 0);
        std::copy(buf.begin(), buf.begin() + static_cast<long>(e.length), f.bytes.begin() + kEthHeaderBytes);
        const Encoded fin = finish_eth_frame(f.bytes, EthHeader{cfg.group_mac, MacAddress{2, 0, 0, 0, 0, 1}, cfg.ethertype}, e.length);
        ASSERT_TRUE(fin.ok());
        f.bytes.resize(fin.length);
        fr.push_back(f);
    };
    const std::vector<vdc::CommB> b(2);
    const std::vector<vdc::CommD> d(2);
    // Cycle 7: module 1's A reply after B (late); module 2's C reply after D (late).
    MessageContext ctx{7, 1, 2, {}};
    add(1000, encode_a_request(buf, cfg, ctx, 1, 2));
    add(2000, encode_a_reply(buf, cfg, ctx, 2, kPkgEnabled, {}));
    add(3000, encode_b(buf, cfg, ctx, 1, b));
    add(4000, encode_a_reply(buf, cfg, ctx, 1, kPkgEnabled, {}));
    add(5000, encode_c_reply(buf, cfg, ctx, 1, kPkgEnabled, {}));
    add(6000, encode_d(buf, cfg, ctx, 1, d));
    add(7000, encode_c_reply(buf, cfg, ctx, 2, kPkgEnabled, {}));
    // Cycle 8: module 2 answers, the master stops the arm, then module 1's A reply arrives.
    ctx.cycle = 8;
    add(10000, encode_a_request(buf, cfg, ctx, 1, 2));
    add(11000, encode_a_reply(buf, cfg, ctx, 2, kPkgEnabled, {}));
    add(12000, encode_state_command(buf, ctx, Profile::compact16, kBroadcast, StateCommandCode::stop));
    add(13000, encode_a_reply(buf, cfg, ctx, 1, kPkgEnabled, {}));
    const std::string p = (dir_ / "late.pcap").string();
    write_pcap(p, fr);
    const RunResult r = dump({"-r", p, "--summary", "--json"});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const json s = json::parse(r.out);
    EXPECT_EQ(s["cycles"], 2);
    EXPECT_EQ(s["complete_cycles"], 0);
    EXPECT_EQ(s["modules"]["1"]["late"], 2);
    EXPECT_EQ(s["modules"]["1"]["lost_a_reply"], 2);  // late in 7, after the stop in 8
    EXPECT_EQ(s["modules"]["1"]["lost_c_reply"], 0);
    EXPECT_EQ(s["modules"]["2"]["late"], 1);
    EXPECT_EQ(s["modules"]["2"]["lost_c_reply"], 1);
    EXPECT_EQ(s["modules"]["2"]["lost_a_reply"], 0);
    EXPECT_EQ(s["lost_replies"], 3);
    EXPECT_EQ(s["per_cycle"][1]["stopped_by_master"], true);
    EXPECT_FALSE(s["per_cycle"][1].contains("cut_by_capture_end"));
    EXPECT_EQ(s["management_messages"], 1);
}

}  // namespace
