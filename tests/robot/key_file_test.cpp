// The bus key file: a key only its owner can read is loaded; anything else is refused with
// the file, the key and what is allowed, before any key byte is used.
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <string>

#include "vdcbus/robot/key_file.hpp"
#include "vdcbus/robot/robot_file_error.hpp"

namespace {

std::string path_of(const char* tag) { return "/tmp/vdc_key_" + std::to_string(::getpid()) + "_" + tag; }

std::string write(const char* tag, const std::string& text, mode_t mode) {
    const std::string p = path_of(tag);
    std::remove(p.c_str());
    std::ofstream(p) << text;
    ::chmod(p.c_str(), mode);
    return p;
}

// The problem the loader names for `path`.
std::string refusal(const std::string& path) {
    try {
        vdc::load_bus_key(path);
    } catch (const vdc::RobotFileError& e) {
        return e.what();
    }
    return "";
}

const std::string kHex = "000102030405060708090a0b0c0d0e0f101112131415161718191a1b1c1d1e1f";

}  // namespace

TEST(BusKey, AKeyOnlyItsOwnerCanReadLoads) {
    const std::string p = write("good", "key_id: 3\nkey: " + kHex + "\n", 0600);
    const vdc::proto::AuthKey k = vdc::load_bus_key(p);
    EXPECT_EQ(k.id, 3);
    for (std::size_t i = 0; i < k.bytes.size(); ++i) EXPECT_EQ(k.bytes[i], i);
    std::remove(p.c_str());
}

TEST(BusKey, AKeyOthersCanReadIsRefusedSayingHowToFixIt) {
    const std::string p = write("open", "key_id: 1\nkey: " + kHex + "\n", 0644);
    const std::string why = refusal(p);
    EXPECT_NE(why.find("mode 0644 lets others read or change the key"), std::string::npos) << why;
    EXPECT_NE(why.find("chmod 600 " + p), std::string::npos) << why;
    std::remove(p.c_str());
}

TEST(BusKey, AnotherUsersKeyIsRefused) {
    ASSERT_EQ(::geteuid(), 0u) << "changing a file's owner needs root (CI runs as root)";
    const std::string p = write("owner", "key_id: 1\nkey: " + kHex + "\n", 0600);
    ASSERT_EQ(::chown(p.c_str(), 65534, 65534), 0);
    const std::string why = refusal(p);
    EXPECT_NE(why.find("owned by uid 65534"), std::string::npos) << why;
    std::remove(p.c_str());
}

TEST(BusKey, BadFieldsNameTheKeyAndWhatIsAllowed) {
    struct Case {
        const char* tag;
        std::string text;
        const char* want;
    };
    for (const Case& c : {Case{"id9", "key_id: 9\nkey: " + kHex + "\n", "key_id: '9' (allowed: 0-7)"},
                          Case{"noid", "key: " + kHex + "\n", "key_id: missing"},
                          Case{"short", "key_id: 1\nkey: 0011\n", "key: 4 characters, not 64 hex digits"},
                          Case{"nothex", "key_id: 1\nkey: " + std::string(64, 'z') + "\n", "not 64 hex digits"},
                          Case{"nokey", "key_id: 1\n", "key: missing"}}) {
        const std::string p = write(c.tag, c.text, 0600);
        const std::string why = refusal(p);
        EXPECT_NE(why.find(c.want), std::string::npos) << c.tag << ": " << why;
        EXPECT_EQ(why.rfind(p + ":", 0), 0u) << why;
        std::remove(p.c_str());
    }
    EXPECT_NE(refusal(path_of("missing")).find("No such file"), std::string::npos);
}

// A fresh key is written 0600, loads, and is not written over.
TEST(BusKey, ANewKeyIsPrivateAndRandom) {
    const std::string a = path_of("new_a"), b = path_of("new_b");
    std::remove(a.c_str());
    std::remove(b.c_str());
    vdc::write_new_bus_key(a, 2);
    vdc::write_new_bus_key(b, 2);
    struct stat st {};
    ASSERT_EQ(::stat(a.c_str(), &st), 0);
    EXPECT_EQ(st.st_mode & 0777, 0600u);
    const auto ka = vdc::load_bus_key(a), kb = vdc::load_bus_key(b);
    EXPECT_EQ(ka.id, 2);
    EXPECT_NE(ka.bytes, kb.bytes);
    EXPECT_THROW(vdc::write_new_bus_key(a, 2), vdc::RobotFileError);
    std::remove(a.c_str());
    std::remove(b.c_str());
}
