#include "vdcbus/module_daemon/module_list.hpp"

#include <algorithm>
#include <charconv>
#include <stdexcept>

namespace vdc::moduled {
namespace {

unsigned parse_index(const std::string& text, const std::string& item, unsigned count, const std::string& robot) {
    unsigned v = 0;
    const char* end = text.data() + text.size();
    const auto r = std::from_chars(text.data(), end, v);
    if (text.empty() || r.ec != std::errc() || r.ptr != end)
        throw std::invalid_argument("--module " + item + ": '" + text + "' is not a module index (allowed: K, A-B or " +
                                    "a comma-separated list of them, 1.." + std::to_string(count) + ")");
    if (v < 1 || v > count)
        throw std::invalid_argument("--module " + item + ": " + robot + " has " + std::to_string(count) +
                                    " modules (allowed: 1.." + std::to_string(count) + ")");
    return v;
}

}  // namespace

std::vector<unsigned> parse_module_list(const std::vector<std::string>& items, unsigned module_count,
                                        const std::string& robot_file) {
    std::vector<unsigned> out;
    for (const std::string& item : items) {
        std::size_t start = 0;
        for (;;) {
            const std::size_t comma = item.find(',', start);
            const std::string part = item.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
            const std::size_t dash = part.find('-');
            unsigned lo = 0, hi = 0;
            if (dash == std::string::npos) {
                lo = hi = parse_index(part, item, module_count, robot_file);
            } else {
                lo = parse_index(part.substr(0, dash), item, module_count, robot_file);
                hi = parse_index(part.substr(dash + 1), item, module_count, robot_file);
                if (hi < lo)
                    throw std::invalid_argument("--module " + item + ": range " + part + " runs backwards");
            }
            for (unsigned k = lo; k <= hi; ++k) {
                if (std::find(out.begin(), out.end(), k) != out.end())
                    throw std::invalid_argument("--module " + item + ": module " + std::to_string(k) +
                                                " is named twice (each module is hosted once)");
                out.push_back(k);
            }
            if (comma == std::string::npos) break;
            start = comma + 1;
        }
    }
    return out;
}

void check_per_module(const std::string& option, const std::vector<std::string>& values, std::size_t modules) {
    if (values.size() <= 1 || values.size() == modules) return;
    throw std::invalid_argument(option + ": given " + std::to_string(values.size()) + " times for " +
                                std::to_string(modules) +
                                " modules (give it once, with {K} for the module index, or once per module)");
}

std::string per_module(const std::string& pattern, unsigned k) {
    std::string s = pattern;
    const std::string key = "{K}", value = std::to_string(k);
    for (std::size_t p = s.find(key); p != std::string::npos; p = s.find(key, p + value.size()))
        s.replace(p, key.size(), value);
    return s;
}

std::string pick(const std::vector<std::string>& values, std::size_t i, std::size_t count, unsigned k) {
    if (values.size() == count && count > 1) return values[i];
    return per_module(values.front(), k);
}

}  // namespace vdc::moduled
