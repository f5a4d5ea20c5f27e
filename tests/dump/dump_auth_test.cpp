// vdc-dump --auth-key on a synthetic tagged capture (tests/dump/auth_scenario.hpp): the verdict
// of every message in text, JSON and the summary's counts; without the key the tags are
// described as unchecked; key file errors (load_bus_key's) end with exit 2 and the reason;
// --json FILE and --version.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <filesystem>

#include "auth_scenario.hpp"
#include "run_tool.hpp"

namespace fs = std::filesystem;
using namespace vdc::dumptest;
using nlohmann::json;
namespace proto = vdc::proto;

namespace {

class DumpAuth : public ::testing::Test {
protected:
    void SetUp() override {
        dir_ = fs::temp_directory_path() / ("vdc_dump_auth_" + std::to_string(::getpid()) + "_" +
                                            ::testing::UnitTest::GetInstance()->current_test_info()->name());
        fs::create_directories(dir_);
        key_ = (dir_ / "bus.key").string();
        write_key_file(key_, test_bus_key());
        // Session 0x0101 whole; then frames of session 0x0303, whose CONFIGURE is missing; an A
        // reply altered with the CRC re-sealed; an untagged D.
        AuthBus bus(test_bus_key());
        bus.session(0x0101, test_nonce(1), 10, 2, 100, 2);
        const std::size_t whole = bus.frames.size();
        AuthBus other(test_bus_key());
        other.session(0x0303, test_nonce(3), 30, 2, 500, 1, false);
        for (const Frame& f : other.frames)
            if (f.type != proto::MsgType::configure && f.type != proto::MsgType::status_report) bus.frames.push_back(f);
        no_key_ = bus.frames.size() - whole;  // 2 ENABLEs, 1 cycle of 7
        Frame altered = bus.frames[whole - 3];  // cycle 101's C reply of module 1
        altered.bytes[kEthHeaderBytes + proto::kHeaderBytes + 4] ^= 0x04;
        reseal_crc(altered);
        bus.frames.push_back(altered);
        std::vector<vdc::CommD> d(2);
        bus.send_raw(master_mac(), bus.config().group_mac, proto::MsgType::d,
                     proto::encode_d(bus.buffer(), bus.config(), {102, 0x0101, 2, {}}, 1, d).length);
        frames_ = bus.frames;
        cap_ = (dir_ / "auth.pcap").string();
        write_pcap(cap_, frames_);
    }
    void TearDown() override { fs::remove_all(dir_); }
    RunResult dump(std::vector<std::string> args) {
        args.insert(args.begin(), VDC_DUMP_BIN);
        return run_tool(args);
    }
    fs::path dir_;
    std::string key_, cap_;
    std::vector<Frame> frames_;
    std::size_t no_key_ = 0;
};

TEST_F(DumpAuth, EveryMessageSaysItsVerdictInJsonAndTheSummaryCountsThem) {
    const RunResult r = dump({"--auth-key", key_, "-r", cap_, "--json", "-"});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto lines = json_lines(r.out);
    ASSERT_EQ(lines.size(), frames_.size());
    const std::size_t whole = frames_.size() - no_key_ - 2;
    for (std::size_t i = 0; i < lines.size(); ++i) {
        const json& a = lines[i]["auth"];
        const std::string want = i < whole                     ? "ok"
                                 : i < whole + no_key_         ? "no_key"
                                 : i == lines.size() - 2       ? "bad"
                                                               : "untagged";
        EXPECT_EQ(a["verdict"], want) << i << " " << lines[i]["type"] << " " << a.dump();
        EXPECT_EQ(a["tagged"], want != "untagged") << i;
        if (want != "untagged") {
            EXPECT_EQ(a["key_id"], 1);
            EXPECT_EQ(a["tag"].get<std::string>().size(), 32u);
        }
    }
    // The first CONFIGURE: bus key, the master's nonce.
    const json& cfg = lines[3]["auth"];
    ASSERT_EQ(lines[3]["type"], "CONFIGURE");
    EXPECT_EQ(cfg["role"], "bus");
    EXPECT_EQ(cfg["nonce"], "0d0e0f101112131415161718191a1b1c");  // test_nonce(1)
    EXPECT_EQ(lines[whole]["auth"]["why"], "no CONFIGURE of session 0x0303 in the capture");
    EXPECT_EQ(lines[lines.size() - 2]["auth"]["why"], "bad tag");
    EXPECT_EQ(lines[lines.size() - 2]["auth"]["role"], "module");

    const RunResult s = dump({"--auth-key", key_, "-r", cap_, "--summary", "--json"});
    ASSERT_EQ(s.exit_code, 0) << s.err;
    const json a = json::parse(s.out)["auth"];
    EXPECT_EQ(a["key"], true);
    EXPECT_EQ(a["tagged"], frames_.size() - 1);
    EXPECT_EQ(a["ok"], whole);
    EXPECT_EQ(a["no_key"], no_key_);
    EXPECT_EQ(a["bad"], 1);
    EXPECT_EQ(a["untagged"], 1);
    EXPECT_EQ(a["unchecked"], 0);
    const RunResult st = dump({"--auth-key", key_, "-r", cap_, "--summary"});
    ASSERT_EQ(st.exit_code, 0) << st.err;
    EXPECT_NE(st.out.find("tags (--auth-key): " + std::to_string(frames_.size() - 1) + " tagged: ok " +
                          std::to_string(whole) + ", bad 1, no key " + std::to_string(no_key_) + "; untagged 1"),
              std::string::npos)
        << st.out;
}

TEST_F(DumpAuth, TextLinesSayTheVerdict) {
    const RunResult r = dump({"--auth-key", key_, "-r", cap_});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_NE(r.out.find("CONFIGURE cycle 2 addr 0x00 session 0x0000 status 0x0001 [idle] compact16 P=72 T=32 crc ok "
                         "tag ok (key 1, nonce, bus key)"),
              std::string::npos)
        << r.out;
    EXPECT_NE(r.out.find("A_REPLY cycle 100 addr 0x01 session 0x0101 status 0x0002 [enabled] compact16 P=5 T=16 crc ok "
                         "tag ok (key 1, module key)"),
              std::string::npos);
    EXPECT_NE(r.out.find("tag no key (key 1, group key: no CONFIGURE of session 0x0303 in the capture)"), std::string::npos);
    EXPECT_NE(r.out.find("C_REPLY cycle 101 addr 0x01 session 0x0101 status 0x0002 [enabled] compact16 P=14 T=16 crc ok "
                         "tag bad (key 1, module key: bad tag)"),
              std::string::npos);
    EXPECT_NE(r.out.find("D cycle 102 addr 0xff session 0x0101 status 0x0002 [running] compact16 P=10 T=0 crc ok untagged"),
              std::string::npos);
}

TEST_F(DumpAuth, WithoutTheKeyTagsAreUnchecked) {
    const RunResult r = dump({"-r", cap_});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_NE(r.out.find("T=32 crc ok tag unchecked (key 1, nonce, bus key)"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("T=16 crc ok tag unchecked (key 1, group key)"), std::string::npos);
    EXPECT_EQ(r.out.find("untagged"), std::string::npos);
    const RunResult j = dump({"-r", cap_, "--json"});
    ASSERT_EQ(j.exit_code, 0) << j.err;
    const auto lines = json_lines(j.out);
    EXPECT_EQ(lines[3]["auth"]["verdict"], "unchecked");
    EXPECT_EQ(lines[3]["auth"]["nonce"], "0d0e0f101112131415161718191a1b1c");
    EXPECT_TRUE(lines.back()["auth"]["verdict"].is_null());  // the untagged D
    const RunResult s = dump({"-r", cap_, "--summary", "--json"});
    ASSERT_EQ(s.exit_code, 0) << s.err;
    const json a = json::parse(s.out)["auth"];
    EXPECT_EQ(a["key"], false);
    EXPECT_EQ(a["unchecked"], frames_.size() - 1);
    EXPECT_EQ(a["ok"], 0);
}

TEST_F(DumpAuth, KeyFileErrorsEndWithExitTwoAndTheReason) {
    ::chmod(key_.c_str(), 0644);
    RunResult r = dump({"--auth-key", key_, "-r", cap_});
    EXPECT_EQ(r.exit_code, 2);
    EXPECT_NE(r.err.find("--auth-key: "), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("mode 0644"), std::string::npos) << r.err;
    EXPECT_TRUE(r.out.empty()) << r.out;
    const std::string bad = (dir_ / "bad.key").string();
    {
        std::ofstream f(bad);
        f << "key_id: 1\nkey: 00112233zz\n";
    }
    ::chmod(bad.c_str(), 0600);
    r = dump({"--auth-key", bad, "-r", cap_});
    EXPECT_EQ(r.exit_code, 2);
    EXPECT_NE(r.err.find("bad.key"), std::string::npos) << r.err;
    r = dump({"--auth-key", (dir_ / "missing.key").string(), "-r", cap_});
    EXPECT_EQ(r.exit_code, 2);
    EXPECT_NE(r.err.find("missing.key"), std::string::npos) << r.err;
    r = dump({"--auth-key", key_});  // the key alone is no input
    EXPECT_EQ(r.exit_code, 2);
}

TEST_F(DumpAuth, JsonToAFileAndVersion) {
    const std::string out = (dir_ / "out.jsonl").string(), sum = (dir_ / "sum.json").string();
    RunResult r = dump({"--auth-key", key_, "-r", cap_, "--json", out});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_TRUE(r.out.empty());
    EXPECT_EQ(json_lines(slurp(out)).size(), frames_.size());
    r = dump({"--auth-key", key_, "-r", cap_, "--summary", "--json", sum});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_EQ(json::parse(slurp(sum))["auth"]["bad"], 1);
    r = dump({"--version"});
    EXPECT_EQ(r.exit_code, 0);
    EXPECT_EQ(r.out.rfind("vdc-dump ", 0), 0u) << r.out;
    r = dump({"--no-such-option"});
    EXPECT_EQ(r.exit_code, 2);
}

}  // namespace
