#include "spec.hpp"

#include <charconv>
#include <cmath>
#include <sstream>
#include <vector>

namespace vdc::impair {
namespace {

std::string_view trim(std::string_view s) {
    while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
    while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
    return s;
}

// A plain decimal ("5", "0.1", "12.50"): no sign, no exponent, no hex, no inf/nan.
bool parse_decimal(std::string_view s, double& out) {
    if (s.empty() || s.find_first_not_of("0123456789.") != std::string_view::npos) return false;
    if (s.find('.') != s.rfind('.') || s == ".") return false;
    const auto r = std::from_chars(s.data(), s.data() + s.size(), out);
    return r.ec == std::errc() && r.ptr == s.data() + s.size() && std::isfinite(out);
}

double parse_percent(std::string_view key, std::string_view v) {
    std::string_view num = v;
    if (!num.empty() && num.back() == '%') num.remove_suffix(1);
    double p = 0.0;
    if (!parse_decimal(num, p) || p > 100.0)
        throw SpecError(std::string(key) + "=" + std::string(v) + ": " + std::string(key) +
                        " is a percentage in [0, 100], e.g. " + std::string(key) + "=5%");
    return p;
}

std::int64_t parse_duration(std::string_view key, std::string_view v) {
    struct Unit {
        std::string_view suffix;
        double ns;
    };
    // "ms" before "s": the longest suffix first.
    static constexpr Unit units[] = {{"us", 1e3}, {"ms", 1e6}, {"s", 1e9}};
    for (const Unit& u : units) {
        if (v.size() <= u.suffix.size() || v.substr(v.size() - u.suffix.size()) != u.suffix) continue;
        double x = 0.0;
        if (!parse_decimal(v.substr(0, v.size() - u.suffix.size()), x)) break;
        const double ns = x * u.ns;
        if (ns > static_cast<double>(kMaxDelayNs)) break;
        return std::llround(ns);
    }
    throw SpecError(std::string(key) + "=" + std::string(v) + ": " + std::string(key) +
                    " is a duration in [0, 1 s] with a unit us, ms or s, e.g. " + std::string(key) + "=200us");
}

std::string percent_text(double p) {
    std::ostringstream s;
    s.precision(12);
    s << p << "%";
    return s.str();
}

std::string duration_text(std::int64_t ns) {
    std::ostringstream s;
    s.precision(12);
    if (ns % 1000 == 0) s << ns / 1000 << "us";
    else s << static_cast<double>(ns) / 1e3 << "us";
    return s.str();
}

}  // namespace

bool ImpairSpec::drop_only() const noexcept {
    ImpairSpec rest = *this;
    rest.drop_pct = 0.0;
    return drop_pct > 0.0 && rest.none();
}

ImpairSpec parse_spec(std::string_view spec) {
    if (trim(spec).empty()) throw SpecError("empty SPEC: give KEY=VALUE items, e.g. drop=5% or delay=200us,jitter=100us");
    ImpairSpec s;
    std::vector<std::string> seen;
    bool has_delay = false, has_jitter = false;
    std::size_t start = 0;
    for (;;) {
        const std::size_t comma = spec.find(',', start);
        const std::string_view item = trim(spec.substr(start, comma == std::string_view::npos ? spec.npos : comma - start));
        const std::size_t eq = item.find('=');
        if (item.empty()) throw SpecError("SPEC '" + std::string(spec) + "': an empty item (two commas, or a comma at an end)");
        if (eq == std::string_view::npos || eq == 0)
            throw SpecError("'" + std::string(item) + "': expected KEY=VALUE with KEY one of drop, dup, reorder, corrupt, delay, jitter");
        const std::string key(trim(item.substr(0, eq)));
        const std::string_view value = trim(item.substr(eq + 1));
        for (const auto& k : seen)
            if (k == key) throw SpecError("'" + std::string(spec) + "': " + key + " given twice");
        seen.push_back(key);
        if (key == "drop") s.drop_pct = parse_percent(key, value);
        else if (key == "dup") s.dup_pct = parse_percent(key, value);
        else if (key == "reorder") s.reorder_pct = parse_percent(key, value);
        else if (key == "corrupt") s.corrupt_pct = parse_percent(key, value);
        else if (key == "delay") s.delay_ns = parse_duration(key, value), has_delay = true;
        else if (key == "jitter") s.jitter_ns = parse_duration(key, value), has_jitter = true;
        else
            throw SpecError("'" + std::string(item) + "': unknown key " + key +
                            "; allowed: drop, dup, reorder, corrupt (percent 0-100), delay, jitter (0-1 s)");
        if (comma == std::string_view::npos) break;
        start = comma + 1;
    }
    if (has_jitter && !has_delay) throw SpecError("jitter=" + duration_text(s.jitter_ns) + " needs a delay (jitter is around it)");
    // Uniform +-J around D: below 0 a frame would leave before it arrived.
    if (s.jitter_ns > s.delay_ns)
        throw SpecError("jitter=" + duration_text(s.jitter_ns) + ": at most the delay (" + duration_text(s.delay_ns) +
                        "), the jitter is uniform in [delay - jitter, delay + jitter]");
    return s;
}

std::string to_string(const ImpairSpec& s) {
    std::vector<std::string> items;
    if (s.drop_pct > 0) items.push_back("drop=" + percent_text(s.drop_pct));
    if (s.delay_ns > 0) items.push_back("delay=" + duration_text(s.delay_ns));
    if (s.jitter_ns > 0) items.push_back("jitter=" + duration_text(s.jitter_ns));
    if (s.dup_pct > 0) items.push_back("dup=" + percent_text(s.dup_pct));
    if (s.reorder_pct > 0) items.push_back("reorder=" + percent_text(s.reorder_pct));
    if (s.corrupt_pct > 0) items.push_back("corrupt=" + percent_text(s.corrupt_pct));
    if (items.empty()) return "none";
    std::string out;
    for (const auto& i : items) out += (out.empty() ? "" : ",") + i;
    return out;
}

std::string spec_grammar() {
    return "SPEC: comma-separated KEY=VALUE items, each key at most once, e.g. drop=5% or delay=200us,jitter=100us\n"
           "  drop=P%     the frame is not forwarded, with probability P\n"
           "  dup=P%      the frame is forwarded twice (the copy right after it)\n"
           "  reorder=P%  the frame is held back and sent right after the next frame of its direction\n"
           "              (alone after 10 ms if no other frame comes)\n"
           "  corrupt=P%  one random bit of the payload after the 14-byte Ethernet header is flipped\n"
           "  delay=T     the frame leaves T after it arrived\n"
           "  jitter=T    the delay is uniform in [delay - T, delay + T]; needs delay, T <= delay (frames closer\n"
           "              together than the jitter can then leave in another order, as on netem)\n"
           "  P: a decimal in [0, 100], '%' optional; T: a decimal with a unit us, ms or s, in [0, 1 s].\n";
}

}  // namespace vdc::impair
