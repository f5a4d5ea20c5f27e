#include "selection.hpp"

#include <algorithm>
#include <cstdio>
#include <stdexcept>

#include "type_names.hpp"

namespace vdc::replay {

const char* verdict_name(Verdict v) {
    switch (v) {
        case Verdict::send: return "sent";
        case Verdict::not_vdc: return "not_vdc";
        case Verdict::corrupt: return "corrupt";
        case Verdict::cut: return "cut";
        case Verdict::type: return "type";
        case Verdict::source: return "source";
        case Verdict::incomplete: return "incomplete";
    }
    return "unknown";
}

Verdict Selection::judge(const dump::DecodedFrame& f) const {
    if (!f.ethernet_ok || !f.is_vdc) return Verdict::not_vdc;
    if (f.captured < f.wire_length) return Verdict::cut;
    // A message that did not decode cannot be judged by type; the receiver would drop it anyway.
    if (!f.header_read || !f.type_known || !f.crc_checked || !f.crc_ok) return Verdict::corrupt;
    if (!types.empty() && !types.count(f.header.type)) return Verdict::type;
    if (!sources.empty() && std::find(sources.begin(), sources.end(), f.eth.src) == sources.end())
        return Verdict::source;
    return Verdict::send;
}

Selection master_frames() {
    Selection s;
    s.types = dump::parse_type_list("master");
    return s;
}

proto::MacAddress parse_mac(std::string_view text) {
    proto::MacAddress m{};
    const auto bad = [&] {
        return std::invalid_argument("'" + std::string(text) + "' is not a MAC address (expected 6 hex bytes as "
                                     "02:00:00:00:00:01)");
    };
    if (text.size() != 17) throw bad();
    for (std::size_t i = 0; i < 6; ++i) {
        if (i > 0 && text[i * 3 - 1] != ':' && text[i * 3 - 1] != '-') throw bad();
        unsigned v = 0;
        for (std::size_t k = 0; k < 2; ++k) {
            const char c = text[i * 3 + k];
            const int d = c >= '0' && c <= '9' ? c - '0' : c >= 'a' && c <= 'f' ? c - 'a' + 10 : c >= 'A' && c <= 'F' ? c - 'A' + 10 : -1;
            if (d < 0) throw bad();
            v = v * 16 + static_cast<unsigned>(d);
        }
        m[i] = static_cast<std::uint8_t>(v);
    }
    return m;
}

std::string mac_text(const proto::MacAddress& m) {
    char s[18];
    std::snprintf(s, sizeof s, "%02x:%02x:%02x:%02x:%02x:%02x", m[0], m[1], m[2], m[3], m[4], m[5]);
    return s;
}

}  // namespace vdc::replay
