#include "ethertype_option.hpp"

#include <exception>

namespace vdc::dump {

bool parse_ethertype(const std::string& s, std::uint16_t& out) {
    try {
        std::size_t pos = 0;
        const unsigned long v = std::stoul(s, &pos, 0);
        if (pos != s.size() || v < 0x0600 || v > 0xFFFF) return false;
        out = static_cast<std::uint16_t>(v);
        return true;
    } catch (const std::exception&) {
        return false;
    }
}

}  // namespace vdc::dump
