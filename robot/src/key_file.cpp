#include "vdcbus/robot/key_file.hpp"

#include <fcntl.h>
#include <sodium.h>
#include <sys/stat.h>
#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "vdcbus/robot/robot_file_error.hpp"

namespace vdc {

namespace {

[[noreturn]] void refuse(const std::string& path, const std::string& key, const std::string& problem,
                         const std::string& allowed) {
    throw RobotFileError(path, 0, key, problem, allowed);
}

char octal(unsigned mode) {
    return static_cast<char>('0' + (mode & 7u));
}

}  // namespace

proto::AuthKey load_bus_key(const std::string& path) {
    // Open first, then check what was opened (no window between the check and the read).
    const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NOFOLLOW);
    if (fd < 0) refuse(path, "file", std::strerror(errno), "a readable bus key file");
    struct stat st {};
    const bool stat_ok = ::fstat(fd, &st) == 0;
    std::string text;
    if (stat_ok && S_ISREG(st.st_mode)) {
        char buf[4096];
        ssize_t n = 0;
        while ((n = ::read(fd, buf, sizeof buf)) > 0) text.append(buf, static_cast<std::size_t>(n));
    }
    ::close(fd);
    if (!stat_ok || !S_ISREG(st.st_mode)) refuse(path, "file", "not a regular file", "a regular file");
    if (st.st_uid != ::geteuid())
        refuse(path, "file", "owned by uid " + std::to_string(st.st_uid) + ", not by the user reading it (uid " +
                                 std::to_string(::geteuid()) + ")",
               "a file of one's own (chown it)");
    if ((st.st_mode & 077) != 0) {
        const std::string mode{'0', octal(st.st_mode >> 6), octal(st.st_mode >> 3), octal(st.st_mode)};
        refuse(path, "file", "mode " + mode + " lets others read or change the key", "mode 0600 or 0400 (chmod 600 " + path + ")");
    }
    YAML::Node doc;
    try {
        doc = YAML::Load(text);
    } catch (const YAML::Exception& e) {
        throw RobotFileError(path, e.mark.line + 1, "file", e.msg, "YAML with key_id and key");
    }
    proto::AuthKey k;
    const YAML::Node id = doc["key_id"], key = doc["key"];
    if (!id) refuse(path, "key_id", "missing", "0-7");
    int v = -1;
    try {
        v = id.as<int>();
    } catch (const YAML::Exception&) {
    }
    if (v < 0 || v > proto::kMaxKeyId) refuse(path, "key_id", "'" + id.Scalar() + "'", "0-7");
    k.id = static_cast<std::uint8_t>(v);
    if (!key) refuse(path, "key", "missing", "64 hex digits (32 bytes)");
    const std::string hex = key.Scalar();
    std::size_t bin_len = 0;
    if (hex.size() != 2 * proto::kAuthKeyBytes ||
        sodium_hex2bin(k.bytes.data(), k.bytes.size(), hex.c_str(), hex.size(), nullptr, &bin_len, nullptr) != 0 ||
        bin_len != k.bytes.size())
        refuse(path, "key", std::to_string(hex.size()) + " characters, not 64 hex digits", "64 hex digits (32 bytes)");
    return k;
}

void write_new_bus_key(const std::string& path, std::uint8_t key_id) {
    if (key_id > proto::kMaxKeyId) refuse(path, "key_id", std::to_string(key_id), "0-7");
    if (sodium_init() < 0) refuse(path, "key", "libsodium could not start", "a working libsodium");
    std::array<std::uint8_t, proto::kAuthKeyBytes> key{};
    randombytes_buf(key.data(), key.size());
    std::array<char, 2 * proto::kAuthKeyBytes + 1> hex{};
    sodium_bin2hex(hex.data(), hex.size(), key.data(), key.size());
    sodium_memzero(key.data(), key.size());
    const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0600);
    if (fd < 0) refuse(path, "file", std::strerror(errno), "a new file");
    std::ostringstream s;
    s << "# vdcbus bus key: every station of one bus shares it; keep it mode 0600\nkey_id: " << int{key_id}
      << "\nkey: " << hex.data() << "\n";
    const std::string text = s.str();
    const bool ok = ::write(fd, text.data(), text.size()) == static_cast<ssize_t>(text.size());
    ::close(fd);
    sodium_memzero(hex.data(), hex.size());
    if (!ok) refuse(path, "file", "could not be written", "a writable directory");
}

std::string key_fingerprint(const proto::AuthKey& key) {
    static const char kLabel[] = "vdcbus key fingerprint";
    crypto_generichash_state st;
    std::array<std::uint8_t, 8> h{};
    crypto_generichash_init(&st, nullptr, 0, h.size());
    crypto_generichash_update(&st, reinterpret_cast<const unsigned char*>(kLabel), sizeof kLabel - 1);
    crypto_generichash_update(&st, &key.id, 1);
    crypto_generichash_update(&st, key.bytes.data(), key.bytes.size());
    crypto_generichash_final(&st, h.data(), h.size());
    std::array<char, 2 * 8 + 1> hex{};
    sodium_bin2hex(hex.data(), hex.size(), h.data(), h.size());
    return std::string(hex.data());
}

proto::Nonce random_nonce() {
    if (sodium_init() < 0) throw std::runtime_error("libsodium could not be initialised (sodium_init failed)");
    proto::Nonce n{};
    randombytes_buf(n.data(), n.size());
    return n;
}

}  // namespace vdc
