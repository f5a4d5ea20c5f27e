#include "candump.hpp"

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <vector>

namespace vdc::dump {
namespace {

int hex(char c) {
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    return -1;
}

std::vector<std::string_view> tokens(std::string_view s) {
    std::vector<std::string_view> v;
    std::size_t i = 0;
    while (i < s.size()) {
        while (i < s.size() && (s[i] == ' ' || s[i] == '\t' || s[i] == '\r')) ++i;
        std::size_t j = i;
        while (j < s.size() && s[j] != ' ' && s[j] != '\t' && s[j] != '\r') ++j;
        if (j > i) v.push_back(s.substr(i, j - i));
        i = j;
    }
    return v;
}

// "(SECONDS.FRACTION)", the fraction 1-9 digits (candump writes 6).
bool parse_timestamp(std::string_view t, std::int64_t& ns) {
    if (t.size() < 4 || t.front() != '(' || t.back() != ')') return false;
    t = t.substr(1, t.size() - 2);
    const std::size_t dot = t.find('.');
    if (dot == std::string_view::npos || dot == 0 || dot > 12 || t.size() - dot - 1 < 1 || t.size() - dot - 1 > 9)
        return false;
    std::int64_t sec = 0, frac = 0;
    for (std::size_t i = 0; i < dot; ++i) {
        if (t[i] < '0' || t[i] > '9') return false;
        sec = sec * 10 + (t[i] - '0');
    }
    std::size_t digits = 0;
    for (std::size_t i = dot + 1; i < t.size(); ++i, ++digits) {
        if (t[i] < '0' || t[i] > '9') return false;
        frac = frac * 10 + (t[i] - '0');
    }
    for (; digits < 9; ++digits) frac *= 10;
    ns = sec * 1'000'000'000 + frac;
    return true;
}

// "ID#DATA", "ID#R[DLC]", "ID##FDATA" (can-utils' lib.c format).
bool parse_frame(std::string_view f, CanRecord& r, std::string& why) {
    const std::size_t hash = f.find('#');
    if (hash != 3 && hash != 8) {
        why = "expected the identifier as 3 (11-bit) or 8 (29-bit) hex digits and '#', got '" + std::string(f) + "'";
        return false;
    }
    std::uint32_t id = 0;
    for (std::size_t i = 0; i < hash; ++i) {
        const int h = hex(f[i]);
        if (h < 0) {
            why = "identifier '" + std::string(f.substr(0, hash)) + "' is not hexadecimal";
            return false;
        }
        id = id << 4 | static_cast<std::uint32_t>(h);
    }
    if (hash == 3 && id > proto::kCanSffMask) {
        why = "11-bit identifier " + std::string(f.substr(0, hash)) + " beyond 7FF";
        return false;
    }
    if (hash == 8 && !(id & kCanErrFlag)) id = (id & kCanEffMask) | kCanEffFlag;  // as candump: 8 digits = extended
    r.can_id = id;
    std::size_t at = hash + 1;
    std::size_t max = proto::kCanClassicData;
    if (at < f.size() && f[at] == '#') {
        if (at + 1 < f.size() && f[at + 1] == '#') {  // CAN XL ("###"): not vdcbus traffic
            r.xl = true;
            return true;
        }
        const int flags = at + 1 < f.size() ? hex(f[at + 1]) : -1;
        if (flags < 0) {
            why = "expected the CAN FD flags digit after '##' (0-F: BRS 1, ESI 2)";
            return false;
        }
        r.fd = true;
        r.fd_flags = static_cast<std::uint8_t>(flags & (kCanFdBrs | kCanFdEsi));
        max = proto::kCanFdData;
        at += 2;
    } else if (at < f.size() && (f[at] == 'R' || f[at] == 'r')) {
        r.can_id |= kCanRtrFlag;
        ++at;
        if (at < f.size()) {
            const int dlc = hex(f[at]);
            if (dlc < 0 || dlc > 8 || at + 1 != f.size()) {
                why = "expected nothing or a DLC digit 0-8 after 'R' (remote frame)";
                return false;
            }
            r.len = static_cast<std::uint8_t>(dlc);
        }
        return true;
    }
    std::size_t n = 0;
    while (at < f.size()) {
        if (f[at] == '.') {
            ++at;
            continue;
        }
        if (f[at] == '_' && !r.fd) {  // _X: the DLC of an 8-byte frame sent with a DLC of 9-F
            if (at + 2 != f.size() || hex(f[at + 1]) < 9 || n != 8) {
                why = "expected '_' and a DLC digit 9-F only after 8 data bytes";
                return false;
            }
            break;
        }
        const int hi = hex(f[at]), lo = at + 1 < f.size() ? hex(f[at + 1]) : -1;
        if (hi < 0 || lo < 0) {
            why = "data '" + std::string(f.substr(hash + 1)) + "': expected pairs of hex digits";
            return false;
        }
        if (n == max) {
            why = "more than " + std::to_string(max) + " data bytes";
            return false;
        }
        r.data[n++] = static_cast<std::uint8_t>(hi << 4 | lo);
        at += 2;
    }
    r.len = static_cast<std::uint8_t>(n);
    return true;
}

}  // namespace

bool parse_candump_line(std::string_view line, CanRecord& out, std::string& why) {
    out = CanRecord{};
    const auto t = tokens(line);
    if (t.size() < 3 || t.size() > 4) {
        why = "expected '(SECONDS.MICROSECONDS) INTERFACE ID#DATA' (candump -l / -L), got " + std::to_string(t.size()) +
              " fields";
        return false;
    }
    if (!parse_timestamp(t[0], out.timestamp_ns)) {
        why = "expected the timestamp as '(SECONDS.MICROSECONDS)', got '" + std::string(t[0]) + "'";
        return false;
    }
    if (!parse_frame(t[2], out, why)) return false;
    if (t.size() == 4 && t[3] != "T" && t[3] != "R") {
        why = "unexpected '" + std::string(t[3]) + "' after the frame (only the direction T or R may follow)";
        return false;
    }
    return true;
}

CandumpReader::CandumpReader(const std::string& path) : path_(path) {
    std::error_code ec;
    if (std::filesystem::is_directory(path, ec)) {
        error_ = path + ": is a directory, expected a candump log";
        return;
    }
    in_.open(path);
    if (!in_) error_ = path + ": " + std::strerror(errno);
}

CandumpReader::Next CandumpReader::next(CanRecord& out) {
    std::string line, why;
    while (std::getline(in_, line)) {
        ++line_no_;
        if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
        if (parse_candump_line(line, out, why)) return Next::record;
        error_ = path_ + ":" + std::to_string(line_no_) + ": " + why;
        return Next::error;
    }
    if (in_.bad()) {
        error_ = path_ + ":" + std::to_string(line_no_) + ": read error";
        return Next::error;
    }
    return Next::end;
}

}  // namespace vdc::dump
