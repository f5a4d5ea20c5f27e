// The descriptor hash a module announces (docs/protocol.md §5.1), computed here with libsodium
// directly, as the tests' independent check of what vdc-scan read: 64 lowercase hex digits.
#pragma once
#include <sodium.h>

#include <cstdio>
#include <stdexcept>
#include <string>

namespace vdc::test {

inline std::string blake2b_256_hex(const std::string& text) {
    if (sodium_init() < 0) throw std::runtime_error("sodium_init failed");
    unsigned char h[32];
    crypto_generichash(h, sizeof h, reinterpret_cast<const unsigned char*>(text.data()), text.size(), nullptr, 0);
    std::string s;
    char t[3];
    for (const unsigned char b : h) {
        std::snprintf(t, sizeof t, "%02x", b);
        s += t;
    }
    return s;
}

}  // namespace vdc::test
