#include "time_format.hpp"

#include <cinttypes>
#include <cstdio>
#include <ctime>

namespace vdc::dump {

std::optional<TimeMode> parse_time_mode(std::string_view s) {
    if (s == "none") return TimeMode::none;
    if (s == "epoch") return TimeMode::epoch;
    if (s == "absolute") return TimeMode::absolute;
    if (s == "delta") return TimeMode::delta;
    if (s == "relative") return TimeMode::relative;
    return std::nullopt;
}

std::string seconds_text(std::int64_t ns) {
    char s[40];
    const bool neg = ns < 0;
    const std::uint64_t a = neg ? static_cast<std::uint64_t>(-(ns + 1)) + 1 : static_cast<std::uint64_t>(ns);
    std::snprintf(s, sizeof s, "%s%" PRIu64 ".%09" PRIu64, neg ? "-" : "", a / 1000000000, a % 1000000000);
    return s;
}

std::string TimeFormat::stamp(std::int64_t ns) {
    record(ns);
    const std::optional<std::int64_t> prev = previous_;
    previous_ = ns;
    switch (mode_) {
        case TimeMode::none: return "";
        case TimeMode::epoch: return seconds_text(ns);
        case TimeMode::delta: return seconds_text(prev ? ns - *prev : 0);
        case TimeMode::relative: return seconds_text(ns - *first_);
        case TimeMode::absolute: {
            std::int64_t sec = ns / 1000000000, frac = ns % 1000000000;
            if (frac < 0) {
                frac += 1000000000;
                --sec;
            }
            const std::time_t t = static_cast<std::time_t>(sec);
            std::tm tm{};
            gmtime_r(&t, &tm);
            char s[64];
            std::snprintf(s, sizeof s, "%04d-%02d-%02d %02d:%02d:%02d.%09" PRId64, tm.tm_year + 1900, tm.tm_mon + 1,
                          tm.tm_mday, tm.tm_hour, tm.tm_min, tm.tm_sec, frac);
            return s;
        }
    }
    return "";
}

}  // namespace vdc::dump
