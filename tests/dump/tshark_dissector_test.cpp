// The Lua dissector (tools/wireshark/vdcbus.lua) under tshark decodes the same synthetic
// capture as vdc-dump: per frame, type, cycle, address, CRC verdict and payload values equal
// vdc-dump --json's; the bit-flipped frame carries the CRC expert info and the saturated D
// the saturation expert info. On CAN FD (DLT_CAN_SOCKETCAN) it reassembles a segmented
// message and shows it on its last segment's packet with the values vdc-dump gives, and marks
// a message on another module's identifier and a segment without its start. Tagged frames
// show AUTH_TAG, the key id, the tag length, the nonce, the tag and the key's role, unchecked.
// Fails when tshark is not installed (./vdcbus deps installs it).
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <sstream>

#include "auth_scenario.hpp"
#include "can_scenario.hpp"
#include "run_tool.hpp"
#include "scenario.hpp"

namespace fs = std::filesystem;
using namespace vdc::dumptest;
using nlohmann::json;

namespace {

std::vector<std::string> split(const std::string& s, char sep) {
    std::vector<std::string> v;
    std::string cur;
    std::istringstream in(s);
    while (std::getline(in, cur, sep)) v.push_back(cur);
    if (!s.empty() && s.back() == sep) v.push_back("");
    return v;
}

std::vector<double> numbers(const std::string& s) {
    std::vector<double> v;
    if (s.empty()) return v;
    for (const auto& x : split(s, ',')) v.push_back(std::stod(x));
    return v;
}

class Tshark : public ::testing::Test {
protected:
    void SetUp() override {
        ASSERT_EQ(run_tool({"tshark", "--version"}).exit_code, 0)
            << "tshark is not installed (Debian package tshark, in ./vdcbus's list: ./vdcbus deps)";
        dir_ = fs::temp_directory_path() / ("vdc_tshark_" + std::to_string(::getpid()));
        fs::create_directories(dir_);
        frames_ = make_scenario();
        cap_ = (dir_ / "s.pcap").string();
        write_pcap(cap_, frames_);
        lua_ = std::string(VDCBUS_SOURCE_DIR) + "/tools/wireshark/vdcbus.lua";
    }
    void TearDown() override {
        if (!dir_.empty()) fs::remove_all(dir_);
    }
    RunResult tshark(std::vector<std::string> extra, const std::string& file = "") {
        std::vector<std::string> a{"tshark", "-n", "-X", "lua_script:" + lua_, "-r", file.empty() ? cap_ : file};
        a.insert(a.end(), extra.begin(), extra.end());
        return run_tool(a);
    }
    fs::path dir_;
    std::string cap_, lua_;
    std::vector<Frame> frames_;
};

// tshark prints doubles with 15 significant digits (DBL_DIG) and vdc-dump with 17, both
// computed as code · S / max in double: they agree to 1e-14 relative; 1e-12 leaves margin.
void expect_same(double a, double b, const std::string& what) {
    EXPECT_NEAR(a, b, 1e-12 * std::max(1.0, std::abs(b))) << what;
}

TEST_F(Tshark, FieldsEqualVdcDumpJson) {
    const std::vector<std::string> fields{"frame.number", "vdcbus.type",   "vdcbus.cycle",  "vdcbus.address",
                                          "vdcbus.session", "vdcbus.profile", "vdcbus.crc_ok", "vdcbus.a.q",
                                          "vdcbus.b.qdot_r", "vdcbus.b.v_x", "vdcbus.b.g_z", "vdcbus.c.f_z",
                                          "vdcbus.c.m_y",  "vdcbus.d.torque", "vdcbus.pkg.address"};
    std::vector<std::string> args{"-T", "fields", "-E", "separator=/t", "-E", "occurrence=a", "-E", "aggregator=,"};
    for (const auto& f : fields) {
        args.push_back("-e");
        args.push_back(f);
    }
    const RunResult t = tshark(args);
    ASSERT_EQ(t.exit_code, 0) << t.err;  // tshark's "running as root" warning goes to stderr
    const RunResult d = run_tool({VDC_DUMP_BIN, "-r", cap_, "--json"});
    ASSERT_EQ(d.exit_code, 0) << d.err;
    std::vector<json> dumps;
    for (const auto& line : split(d.out, '\n'))
        if (!line.empty()) dumps.push_back(json::parse(line));
    std::vector<std::vector<std::string>> rows;
    for (const auto& line : split(t.out, '\n'))
        if (!line.empty()) rows.push_back(split(line, '\t'));
    ASSERT_EQ(rows.size(), frames_.size()) << t.out;
    ASSERT_EQ(dumps.size(), frames_.size());
    int values_compared = 0;
    for (std::size_t i = 0; i < rows.size(); ++i) {
        const auto& r = rows[i];
        const json& j = dumps[i];
        ASSERT_EQ(r.size(), fields.size()) << "row " << i;
        const std::string at = "frame " + r[0];
        EXPECT_EQ(std::stoi(r[1], nullptr, 16), j["type_code"].get<int>()) << at;
        EXPECT_EQ(std::stoul(r[2]), j["cycle"].get<unsigned long>()) << at;
        EXPECT_EQ(std::stoi(r[3]), j["address"].get<int>()) << at;
        EXPECT_EQ(std::stoi(r[4], nullptr, 0), j["session"].get<int>()) << at;
        EXPECT_EQ(std::stoi(r[5]), j["profile"] == "compact16" ? 0 : 1) << at;
        const bool crc_ok = r[6] == "1" || r[6] == "True";
        EXPECT_EQ(crc_ok, j["crc_ok"].get<bool>()) << at << " crc field '" << r[6] << "'";
        if (!crc_ok) continue;
        auto compare = [&](int col, const char* key, int index) {
            const auto got = numbers(r[col]);
            const json& pk = j["packages"];
            std::vector<double> want;
            for (const auto& p : pk)
                if (p.contains(key)) want.push_back(index < 0 ? p[key].get<double>() : p[key][index].get<double>());
            ASSERT_EQ(got.size(), want.size()) << at << " " << fields[col];
            for (std::size_t k = 0; k < got.size(); ++k) {
                expect_same(got[k], want[k], at + " " + fields[col]);
                ++values_compared;
            }
        };
        compare(7, "joint_position_rad", -1);
        compare(8, "required_joint_velocity_rad_s", -1);
        compare(9, "velocity_linear_m_s", 0);
        compare(10, "gravity_up_m_s2", 2);
        compare(11, "required_net_force_N", 2);
        compare(12, "required_net_moment_Nm", 1);
        compare(13, "projection_torque_Nm", -1);
        std::vector<double> pkg_addr = numbers(r[14]);
        ASSERT_EQ(pkg_addr.size(), j["packages"].size()) << at;
        for (std::size_t k = 0; k < pkg_addr.size(); ++k)
            EXPECT_EQ(static_cast<int>(pkg_addr[k]), j["packages"][k]["address"].get<int>()) << at;
    }
    // 4 cycles × 3 + 2 intact A replies, 5 × 3 × 3 B values, 5 × 3 × 2 C + 1 dup + 1 stale, 5 × 3 D.
    EXPECT_GT(values_compared, 100);
}

TEST_F(Tshark, CrcAndSaturationExpertInfo) {
    const RunResult crc = tshark({"-Y", "vdcbus.crc.bad", "-T", "fields", "-e", "frame.number", "-e", "vdcbus.cycle",
                                  "-e", "vdcbus.address", "-e", "_ws.expert.message"});
    ASSERT_EQ(crc.exit_code, 0) << crc.err;
    std::size_t corrupt_index = 0;
    for (std::size_t i = 0; i < frames_.size(); ++i)
        if (frames_[i].corrupt) corrupt_index = i + 1;
    const auto lines = split(crc.out, '\n');
    ASSERT_GE(lines.size(), 1u);
    const auto cols = split(lines[0], '\t');
    ASSERT_GE(cols.size(), 4u) << crc.out;
    EXPECT_EQ(std::stoul(cols[0]), corrupt_index);
    EXPECT_EQ(cols[1], "103");
    EXPECT_EQ(cols[2], "1");
    EXPECT_NE(cols[3].find("bad_crc"), std::string::npos) << cols[3];
    EXPECT_TRUE(lines.size() == 1 || lines[1].empty()) << "only one frame is corrupt:\n" << crc.out;

    const RunResult sat = tshark({"-Y", "vdcbus.saturated", "-T", "fields", "-e", "vdcbus.type", "-e", "vdcbus.cycle"});
    ASSERT_EQ(sat.exit_code, 0) << sat.err;
    EXPECT_EQ(sat.out, "0x05\t104\n");
}

TEST_F(Tshark, ScalePreferenceChangesValues) {
    // With torque full scale 200 N·m the same codes decode to twice the torque.
    const RunResult t = tshark({"-o", "vdcbus.scale_torque:200", "-Y", "vdcbus.type == 5 && vdcbus.cycle == 100", "-T",
                                "fields", "-e", "vdcbus.d.torque"});
    ASSERT_EQ(t.exit_code, 0) << t.err;
    const auto v = numbers(split(t.out, '\n').at(0));
    ASSERT_EQ(v.size(), 3u) << t.out;
    // Sent 2.5 N·m at S = 100: code 819; at S = 200 it reads 819 · 200 / 32767 ≈ 4.9989.
    EXPECT_NEAR(v[0], 819.0 * 200.0 / 32767.0, 1e-12);
}

// pcapng (written by Wireshark's editcap from the same capture): vdc-dump reads it through
// libpcap and reports exactly the same summary as for the pcap file.
TEST_F(Tshark, PcapngGivesTheSameSummary) {
    ASSERT_EQ(run_tool({"editcap", "-h"}).exit_code, 0) << "editcap (wireshark-common) missing";
    const std::string ng = (dir_ / "s.pcapng").string();
    const RunResult conv = run_tool({"editcap", "-F", "pcapng", cap_, ng});
    ASSERT_EQ(conv.exit_code, 0) << conv.err;
    ASSERT_NE(slurp(ng).substr(0, 4), slurp(cap_).substr(0, 4)) << "editcap did not write pcapng";
    const RunResult a = run_tool({VDC_DUMP_BIN, "-r", cap_, "--summary", "--json"});
    const RunResult b = run_tool({VDC_DUMP_BIN, "-r", ng, "--summary", "--json"});
    ASSERT_EQ(a.exit_code, 0) << a.err;
    ASSERT_EQ(b.exit_code, 0) << b.err;
    EXPECT_EQ(json::parse(a.out), json::parse(b.out));
}

// CAN FD: a full32 B (116 bytes: 2 segments) with a single-frame A reply of another module
// between its segments, a D on another module's identifier, and the second segment of a B whose
// first segment is missing.
TEST_F(Tshark, CanFdSegmentedMessageIsReassembled) {
    using namespace vdc::proto;
    ProtocolConfig full;
    full.profile = Profile::full32;
    const ProtocolConfig compact;
    const MessageContext ctx{300, 0x55, 2, {}};
    std::vector<std::uint8_t> buf(1024);
    std::vector<CanFrame> seg(kMaxSegments);
    std::vector<CanFrameRec> frames;
    std::int64_t t = kCanT0;
    auto segment = [&](const Encoded& e, std::uint32_t id) {
        EXPECT_TRUE(e.ok());
        const Encoded s = can_segment(std::span(buf).first(e.length), id, CanMode::fd, seg);
        EXPECT_TRUE(s.ok());
        return std::vector<CanFrame>(seg.begin(), seg.begin() + static_cast<long>(s.length));
    };
    auto add = [&](const CanFrame& f) {
        CanFrameRec r;
        r.ts_ns = (t += 10'000);
        r.frame = f;
        r.raw_id = f.id;
        frames.push_back(r);
    };
    vdc::CommB b;
    b.velocity << 0.1, -0.2, 0.3, 0.4, -0.5, 0.6;
    b.required_velocity << 0.11, -0.21, 0.31, 0.41, -0.51, 0.61;
    b.required_joint_velocity = 0.75;
    b.gravity_up << 0.0, 0.0, 9.81;
    b.required_acceleration << 1.5, -2.5, 3.5, -4.5, 5.5, -6.5;
    b.required_joint_acceleration = -7.25;
    b.has_required_acceleration = true;
    const vdc::CommB one[1] = {b};
    const auto b_segs = segment(encode_b(buf, full, ctx, 2, one), can_id(CanFunction::b, 2));
    ASSERT_EQ(b_segs.size(), 2u);
    vdc::CommA a;
    a.joint_position = 0.625;
    const auto a_segs = segment(encode_a_reply(buf, compact, ctx, 1, kPkgEnabled, a), can_id(CanFunction::a_reply, 1));
    ASSERT_EQ(a_segs.size(), 1u);
    vdc::CommD d;
    d.projection_torque = 1.25;
    const vdc::CommD dd[1] = {d};
    const auto liar = segment(encode_d(buf, compact, ctx, 3, dd), can_id(CanFunction::d, 2));  // module 3's D on node 2
    const auto headless = segment(encode_b(buf, full, ctx, 3, one), can_id(CanFunction::b, 3));
    add(b_segs[0]);    // frame 1
    add(a_segs[0]);    // frame 2
    add(b_segs[1]);    // frame 3: the B is complete here
    add(liar[0]);      // frame 4
    add(headless[1]);  // frame 5: segment 1 without segment 0
    const std::string p = (dir_ / "can.pcap").string();
    write_can_pcap(p, frames, 227);

    const RunResult t1 = tshark({"-Y", "vdcbus.type", "-T", "fields", "-E", "separator=/t", "-e", "frame.number", "-e",
                                 "vdcbus.type", "-e", "vdcbus.cycle", "-e", "vdcbus.can.id", "-e", "vdcbus.can.segments",
                                 "-e", "vdcbus.b.qdot_r", "-e", "vdcbus.b.dvr_x", "-e", "vdcbus.b.qddot_r", "-e",
                                 "vdcbus.b.w_z", "-e", "vdcbus.a.q", "-e", "vdcbus.d.torque", "-e", "vdcbus.can.identity_ok"},
                                p);
    ASSERT_EQ(t1.exit_code, 0) << t1.err;
    std::vector<std::vector<std::string>> rows;
    for (const auto& line : split(t1.out, '\n'))
        if (!line.empty()) rows.push_back(split(line, '\t'));
    ASSERT_EQ(rows.size(), 3u) << t1.out;
    // The B on frame 3 (its LAST segment), reassembled from frames 1 and 3.
    EXPECT_EQ(rows[0][0], "2");
    EXPECT_EQ(std::stoi(rows[0][1], nullptr, 16), 0x02);
    EXPECT_EQ(rows[1][0], "3");
    EXPECT_EQ(std::stoi(rows[1][1], nullptr, 16), 0x03);
    EXPECT_EQ(rows[1][2], "300");
    EXPECT_EQ(std::stoi(rows[1][3], nullptr, 16), 0x182);  // function 3, node 2
    EXPECT_EQ(rows[1][4], "2");
    EXPECT_EQ(rows[2][0], "4");
    EXPECT_EQ(rows[2][11], "0") << "module 3's D on node 2's identifier";
    EXPECT_EQ(rows[1][11], "1");
    // The values are vdc-dump's for the same capture (full32: the float as sent).
    const RunResult dj = run_tool({VDC_DUMP_BIN, "-r", p, "--json"});
    ASSERT_EQ(dj.exit_code, 0) << dj.err;
    std::vector<json> msgs;
    for (const auto& line : split(dj.out, '\n'))
        if (!line.empty()) msgs.push_back(json::parse(line));
    ASSERT_EQ(msgs.size(), 4u) << dj.out;  // A reply, B, D, the segment error
    const json& jb = msgs[1]["packages"][0];
    EXPECT_EQ(msgs[1]["segments"], 2);
    expect_same(std::stod(rows[1][5]), jb["required_joint_velocity_rad_s"].get<double>(), "qdot_r");
    expect_same(std::stod(rows[1][6]), jb["required_acceleration_linear_m_s2"][0].get<double>(), "dvr_x");
    expect_same(std::stod(rows[1][7]), jb["required_joint_acceleration_rad_s2"].get<double>(), "qddot_r");
    expect_same(std::stod(rows[1][8]), jb["velocity_angular_rad_s"][2].get<double>(), "w_z");
    EXPECT_NEAR(std::stod(rows[1][7]), -7.25, 1e-6);
    expect_same(std::stod(rows[0][9]), msgs[0]["packages"][0]["joint_position_rad"].get<double>(), "q");
    expect_same(std::stod(rows[2][10]), msgs[2]["packages"][0]["projection_torque_Nm"].get<double>(), "torque");
    EXPECT_EQ(msgs[2]["identity_ok"], false);
    EXPECT_EQ(msgs[3]["error"], "segment_without_start");

    const RunResult ex = tshark({"-Y", "vdcbus.can.identity || vdcbus.can.segment_error", "-T", "fields", "-e",
                                 "frame.number", "-e", "_ws.expert.message"},
                                p);
    ASSERT_EQ(ex.exit_code, 0) << ex.err;
    const auto el = split(ex.out, '\n');
    ASSERT_GE(el.size(), 2u) << ex.out;
    EXPECT_EQ(split(el[0], '\t')[0], "4");
    EXPECT_NE(el[0].find("belong on 0x103"), std::string::npos) << el[0];  // D, node 3
    EXPECT_EQ(split(el[1], '\t')[0], "5");
    EXPECT_NE(el[1].find("segment_without_start"), std::string::npos) << el[1];
    // The field tree on the last segment's packet is the Ethernet one: a package subtree.
    const RunResult v = tshark({"-Y", "frame.number == 3", "-V"}, p);
    ASSERT_EQ(v.exit_code, 0) << v.err;
    EXPECT_NE(v.out.find("Package B, module 2"), std::string::npos) << v.out;
    EXPECT_NE(v.out.find("Segments of this message: 2"), std::string::npos) << v.out;
    EXPECT_NE(v.out.find("qddot_kr required joint acceleration (rad/s^2): -7.25"), std::string::npos) << v.out;
}

// A tagged session (key id 5): every tagged frame shows AUTH_TAG, the key id, the tag length
// (32 with the nonce for CONFIGURE and the acceptance, else 16), the nonce and the tag bytes
// vdc-dump shows for it, the key's role, and says it is unchecked.
TEST_F(Tshark, TaggedFramesShowKeyIdTagLengthNonceAndTag) {
    AuthBus bus(test_bus_key(5));
    bus.session(0x0101, test_nonce(1), 10, 2, 100, 1);
    const std::string p = (dir_ / "auth.pcap").string();
    write_pcap(p, bus.frames);
    const RunResult t = tshark({"-T", "fields", "-E", "separator=/t", "-e", "frame.number", "-e", "vdcbus.flags.auth_tag",
                                "-e", "vdcbus.flags.key_id", "-e", "vdcbus.tag_length", "-e", "vdcbus.nonce", "-e",
                                "vdcbus.tag", "-e", "vdcbus.auth.role", "-e", "vdcbus.auth.checked", "-e", "vdcbus.crc_ok"},
                               p);
    ASSERT_EQ(t.exit_code, 0) << t.err;
    const RunResult d = run_tool({VDC_DUMP_BIN, "-r", p, "--json"});
    ASSERT_EQ(d.exit_code, 0) << d.err;
    const auto dumps = json_lines(d.out);
    std::vector<std::vector<std::string>> rows;
    for (const auto& line : split(t.out, '\n'))
        if (!line.empty()) rows.push_back(split(line, '\t'));
    ASSERT_EQ(rows.size(), bus.frames.size()) << t.out;
    ASSERT_EQ(dumps.size(), bus.frames.size());
    auto bare = [](std::string h) {
        h.erase(std::remove(h.begin(), h.end(), ':'), h.end());
        return h;
    };
    auto truth = [](const std::string& v) { return v == "1" || v == "True"; };
    int with_nonce = 0;
    for (std::size_t i = 0; i < rows.size(); ++i) {
        const auto& r = rows[i];
        const json& a = dumps[i]["auth"];
        ASSERT_EQ(r.size(), 9u) << "row " << i << ": " << t.out;
        EXPECT_TRUE(truth(r[1])) << i << " auth_tag '" << r[1] << "'";
        EXPECT_EQ(r[2], "5") << i;
        EXPECT_EQ(std::stoi(r[3]), dumps[i]["tag_length"].get<int>()) << i;
        EXPECT_EQ(bare(r[5]), a["tag"].get<std::string>()) << i;
        EXPECT_EQ(r[6], a["role"].get<std::string>()) << i;
        EXPECT_FALSE(truth(r[7])) << i;
        EXPECT_TRUE(truth(r[8])) << i;
        if (a["nonce"].is_null()) {
            EXPECT_EQ(r[3], "16") << i;
            EXPECT_TRUE(r[4].empty()) << i;
        } else {
            EXPECT_EQ(r[3], "32") << i;
            EXPECT_EQ(bare(r[4]), a["nonce"].get<std::string>()) << i;
            ++with_nonce;
        }
    }
    EXPECT_EQ(with_nonce, 4);  // 2 CONFIGUREs, 2 acceptances
    // The first CONFIGURE (frame 4) in the tree: what the trailer holds and why it is unchecked.
    const RunResult v = tshark({"-Y", "frame.number == 4", "-V"}, p);
    ASSERT_EQ(v.exit_code, 0) << v.err;
    EXPECT_NE(v.out.find("Key id: 5"), std::string::npos) << v.out;
    EXPECT_NE(v.out.find("Tag length: 32"), std::string::npos) << v.out;
    EXPECT_NE(v.out.find("Sender's session nonce: 0d0e0f101112131415161718191a1b1c"), std::string::npos) << v.out;
    EXPECT_NE(v.out.find("unchecked: needs the bus key (vdc-dump --auth-key)"), std::string::npos) << v.out;
    EXPECT_NE(v.out.find("Key that checks it: bus key"), std::string::npos) << v.out;
}

}  // namespace
