// The Lua dissector (tools/wireshark/vdcbus.lua) under tshark decodes the same synthetic
// capture as vdc-dump: per frame, type, cycle, address, CRC verdict and payload values equal
// vdc-dump --json's; the bit-flipped frame carries the CRC expert info and the saturated D
// the saturation expert info. Skipped when tshark is not installed.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <filesystem>
#include <sstream>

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
        if (run_tool({"tshark", "--version"}).exit_code != 0)
            GTEST_SKIP() << "tshark is not installed (Debian package tshark, in ./vdcbus's list): skipping the dissector test";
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
    RunResult tshark(std::vector<std::string> extra) {
        std::vector<std::string> a{"tshark", "-n", "-X", "lua_script:" + lua_, "-r", cap_};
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
    if (run_tool({"editcap", "-h"}).exit_code != 0) GTEST_SKIP() << "editcap (wireshark-common) missing";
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

}  // namespace
