// The names of the bits set in a fault word, '|'-separated ("encoder|over_current"), "none"
// for 0, "bitN" for a bit without a name. Header-only: the protocol's and the joint drivers'
// fault texts both use it and neither links the support library.
#pragma once
#include <cstdint>
#include <span>
#include <string>

namespace vdc::support {

inline std::string bit_names(std::uint32_t bits, std::span<const char* const> names) {
    std::string s;
    for (unsigned i = 0; i < 32; ++i) {
        if ((bits & (1u << i)) == 0) continue;
        if (!s.empty()) s += '|';
        s += i < names.size() ? std::string(names[i]) : "bit" + std::to_string(i);
    }
    return s.empty() ? "none" : s;
}

}  // namespace vdc::support
