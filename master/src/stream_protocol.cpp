// Stream wire format, version 1 (stream_protocol.hpp, docs/streaming.md).
#include "vdcbus/master/stream_protocol.hpp"

#include <charconv>
#include <cmath>

#include <fmt/format.h>

namespace vdc::master {
namespace {

// Splits at runs of blanks (a line's own end included); `rest` (if given) receives everything after the first `max` fields.
std::vector<std::string_view> fields(std::string_view s, std::size_t max = 0, std::string_view* rest = nullptr) {
    std::vector<std::string_view> out;
    std::size_t i = 0;
    while (i < s.size()) {
        while (i < s.size() && (s[i] == ' ' || s[i] == '\t' || s[i] == '\r' || s[i] == '\n')) ++i;
        if (i >= s.size()) break;
        if (max != 0 && out.size() == max) {
            if (rest) *rest = s.substr(i);
            break;
        }
        std::size_t j = i;
        while (j < s.size() && s[j] != ' ' && s[j] != '\t' && s[j] != '\r' && s[j] != '\n') ++j;
        out.push_back(s.substr(i, j - i));
        i = j;
    }
    return out;
}

bool to_double(std::string_view s, double& v) {
    const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
    return r.ec == std::errc() && r.ptr == s.data() + s.size();
}

bool to_u64(std::string_view s, std::uint64_t& v) {
    const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
    return r.ec == std::errc() && r.ptr == s.data() + s.size();
}

std::string number(double v) { return fmt::format("{}", v); }  // shortest text that reads back exactly

}  // namespace

const char* to_string(StreamMode m) noexcept {
    switch (m) {
        case StreamMode::starting: return "starting";
        case StreamMode::waiting: return "waiting";
        case StreamMode::streaming: return "streaming";
        case StreamMode::holding: return "holding";
        case StreamMode::held: return "held";
    }
    return "?";
}

HelloResult parse_hello(std::string_view line) {
    const auto f = fields(line);
    HelloResult r;
    std::uint64_t v = 0;
    if (f.size() != 2 || f[0] != kStreamMagic || !to_u64(f[1], v)) {
        r.error = fmt::format("expected '{} {}' as the first line", kStreamMagic, kStreamVersion);
        return r;
    }
    if (v != static_cast<std::uint64_t>(kStreamVersion)) {
        r.error = fmt::format("version {} is not supported (this master speaks {} {})", f[1], kStreamMagic, kStreamVersion);
        return r;
    }
    r.version = kStreamVersion;
    return r;
}

ParsedLine parse_line(std::string_view line, std::size_t n) {
    ParsedLine p;
    const auto f = fields(line);
    if (f.size() == 1 && f[0] == "BYE") {
        p.kind = LineKind::bye;
        return p;
    }
    if (f.empty() || f[0] != "SP") {
        p.error = "parse: expected SP <seq> <t> and 3 numbers per joint, or BYE";
        return p;
    }
    if (f.size() < 2 || !to_u64(f[1], p.setpoint.seq)) {
        p.error = "parse: <seq> must be an unsigned integer";
        return p;
    }
    p.has_seq = true;
    if (f.size() != 3 + 3 * n) {
        p.error = fmt::format("parse: {} numbers after <seq> <t>, expected {} (q qd qdd for each of {} joints)",
                              f.size() < 3 ? 0 : f.size() - 3, 3 * n, n);
        return p;
    }
    if (!to_double(f[2], p.setpoint.t_s) || !std::isfinite(p.setpoint.t_s)) {
        p.error = fmt::format("parse: <t> '{}' is not a finite number of seconds", f[2]);
        return p;
    }
    p.setpoint.n = static_cast<std::uint32_t>(n);
    static constexpr const char* kWhat[3] = {"q", "qd", "qdd"};
    for (std::size_t k = 0; k < n; ++k) {
        double v[3];
        for (int i = 0; i < 3; ++i) {
            const std::string_view s = f[3 + 3 * k + static_cast<std::size_t>(i)];
            if (!to_double(s, v[i]) || !std::isfinite(v[i])) {
                p.error = fmt::format("parse: joint {} {} '{}' is not a finite number", k + 1, kWhat[i], s);
                return p;
            }
        }
        p.setpoint.joint[k] = {v[0], v[1], v[2]};
    }
    p.kind = LineKind::setpoint;
    return p;
}

std::string format_setpoint(const StreamSetpoint& sp) {
    std::string s = fmt::format("SP {} {}", sp.seq, number(sp.t_s));
    for (std::size_t k = 0; k < sp.n; ++k)
        s += fmt::format(" {} {} {}", number(sp.joint[k].position), number(sp.joint[k].velocity),
                         number(sp.joint[k].acceleration));
    return s + "\n";
}

std::string format_hello_reply(std::size_t n, double rate_hz, const StreamOptions& o) {
    return fmt::format("{} {} joints {} rate {} timeout {} max_step {} max_velocity_step {} max_acceleration {}\n",
                       kStreamMagic, kStreamVersion, n, number(rate_hz), number(o.timeout_s), number(o.max_step),
                       number(o.max_velocity_step), number(o.max_acceleration));
}

std::string format_limit(std::size_t k, const StreamJointLimits& l) {
    return fmt::format("LIMIT {} {} {} {} {}\n", k, number(l.position_min), number(l.position_max), number(l.velocity),
                       number(l.acceleration));
}

std::string format_notice(const StreamNotice& n) {
    switch (n.kind) {
        case StreamNoticeKind::ack: return fmt::format("ACK {}\n", n.seq);
        case StreamNoticeKind::skip: return fmt::format("SKIP {}\n", n.seq);
        case StreamNoticeKind::reject: return fmt::format("REJECT {} {}\n", n.seq, n.reason.view());
        case StreamNoticeKind::state: {
            std::string s = fmt::format("STATE {} {}", to_string(n.mode), number(n.t_s));
            for (std::size_t k = 0; k < n.n; ++k) s += " " + number(n.q[k]);
            return s + "\n";
        }
    }
    return "ERROR internal\n";
}

ServerLine parse_server_line(std::string_view line) {
    ServerLine r;
    while (!line.empty() && (line.back() == '\n' || line.back() == '\r')) line.remove_suffix(1);
    std::string_view rest;
    const auto head = fields(line, 2, &rest);
    if (head.empty()) return r;
    auto all_numbers = [&](std::size_t from) {
        const auto f = fields(line);
        for (std::size_t i = from; i < f.size(); ++i) {
            double v = 0.0;
            if (!to_double(f[i], v)) return false;
            r.numbers.push_back(v);
        }
        return true;
    };
    if (head[0] == kStreamMagic) {
        // VDCSTREAM 1 joints N rate HZ timeout S max_step R max_velocity_step V max_acceleration A
        const auto f = fields(line);
        if (f.size() != 14) return r;
        for (std::size_t i = 3; i < f.size(); i += 2) {
            double v = 0.0;
            if (!to_double(f[i], v)) return r;
            r.numbers.push_back(v);
        }
        r.kind = ServerLine::hello;
    } else if (head[0] == "LIMIT") {
        if (all_numbers(1) && r.numbers.size() == 5) r.kind = ServerLine::limit;
    } else if (head[0] == "STATE" && head.size() == 2) {
        r.text = std::string(head[1]);
        if (all_numbers(2)) r.kind = ServerLine::state;
    } else if ((head[0] == "ACK" || head[0] == "SKIP" || head[0] == "REJECT") && head.size() == 2) {
        if (head[1] != "-" && !to_u64(head[1], r.seq)) return r;
        r.kind = head[0] == "ACK" ? ServerLine::ack : head[0] == "SKIP" ? ServerLine::skip : ServerLine::reject;
        r.text = std::string(rest);
    } else if (head[0] == "ERROR") {
        r.kind = ServerLine::error;
        r.text = std::string(line.substr(std::min(line.size(), std::size_t{6})));
    }
    return r;
}

}  // namespace vdc::master
