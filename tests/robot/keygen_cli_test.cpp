// vdc-keygen as an operator runs it: a new key file is 0600 and loads as the programs load it,
// the fingerprint it prints is the key's, an existing file is never overwritten, and bad
// usage exits 2 saying why.
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstdio>
#include <string>

#include "command_output.hpp"
#include "vdcbus/robot/key_file.hpp"

namespace {
std::string tmp_key(const char* tag) { return "/tmp/vdckg" + std::string(tag) + std::to_string(::getpid()) + ".key"; }
}  // namespace

TEST(Keygen, MakesAKeyOnlyItsOwnerCanReadAndPrintsItsFingerprint) {
    const std::string path = tmp_key("a");
    std::remove(path.c_str());
    const auto [rc, out] = vdc::test::command_output(std::string(VDC_KEYGEN_BIN) + " --key-id 3 " + path);
    ASSERT_EQ(rc, 0) << out;
    struct stat st {};
    ASSERT_EQ(::stat(path.c_str(), &st), 0);
    EXPECT_EQ(st.st_mode & 0777, 0600u);
    const vdc::proto::AuthKey key = vdc::load_bus_key(path);
    EXPECT_EQ(key.id, 3);
    const std::string fp = vdc::key_fingerprint(key);
    EXPECT_EQ(fp.size(), 16u);
    EXPECT_NE(out.find("key id 3, fingerprint " + fp), std::string::npos) << out;
    const auto [rc_show, shown] = vdc::test::command_output(std::string(VDC_KEYGEN_BIN) + " --show " + path);
    EXPECT_EQ(rc_show, 0) << shown;
    EXPECT_NE(shown.find(fp), std::string::npos) << shown;
    // Never over an existing key (the stations holding it would be locked out).
    const auto [rc_again, again] = vdc::test::command_output(std::string(VDC_KEYGEN_BIN) + " " + path);
    EXPECT_EQ(rc_again, 2) << again;
    EXPECT_EQ(vdc::key_fingerprint(vdc::load_bus_key(path)), fp);
    std::remove(path.c_str());
}

TEST(Keygen, TwoKeysHaveDifferentFingerprintsAndBadUsageExitsTwo) {
    const std::string a = tmp_key("b"), b = tmp_key("c");
    std::remove(a.c_str());
    std::remove(b.c_str());
    ASSERT_EQ(vdc::test::command_output(std::string(VDC_KEYGEN_BIN) + " " + a).first, 0);
    ASSERT_EQ(vdc::test::command_output(std::string(VDC_KEYGEN_BIN) + " " + b).first, 0);
    EXPECT_NE(vdc::key_fingerprint(vdc::load_bus_key(a)), vdc::key_fingerprint(vdc::load_bus_key(b)));
    ::chmod(a.c_str(), 0644);
    const auto [rc_mode, mode] = vdc::test::command_output(std::string(VDC_KEYGEN_BIN) + " --show " + a);
    EXPECT_EQ(rc_mode, 2);
    EXPECT_NE(mode.find("mode 0644"), std::string::npos) << mode;
    const auto [rc_id, id] = vdc::test::command_output(std::string(VDC_KEYGEN_BIN) + " --key-id 9 /tmp/x.key");
    EXPECT_EQ(rc_id, 2) << id;
    EXPECT_NE(id.find("--key-id"), std::string::npos) << id;
    std::remove(a.c_str());
    std::remove(b.c_str());
}
