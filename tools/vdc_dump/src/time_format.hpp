// How vdc-dump's text stamps each line (--time), after tcpdump's -t family:
//   none      no stamp                                  (tcpdump -t)
//   epoch     seconds since the epoch, "1700000000.000120000"  (tcpdump -tt; the default)
//   absolute  UTC date and time, "2023-11-14 22:13:20.000120000" (tcpdump -tttt, but UTC)
//   delta     since the previous line, "0.000120000"    (tcpdump -ttt)
//   relative  since the first record of the capture     (tcpdump -ttttt)
// Always nanoseconds (a microsecond capture shows zeros). JSON keeps "ts" as epoch seconds.
// Pure: it remembers the first and the previous stamp.
#pragma once
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

namespace vdc::dump {

enum class TimeMode { none, epoch, absolute, delta, relative };

// "none", "epoch", ...: nullopt for another word.
std::optional<TimeMode> parse_time_mode(std::string_view s);
inline constexpr const char* kTimeModeNames = "none, epoch, absolute, delta, relative";

class TimeFormat {
public:
    explicit TimeFormat(TimeMode m = TimeMode::epoch) : mode_(m) {}
    // Every record read, shown or not: `relative` counts from the first.
    void record(std::int64_t ns) {
        if (!first_) first_ = ns;
    }
    // The stamp of a line about to be printed ("" for none); `delta` counts from the last one.
    std::string stamp(std::int64_t ns);
    TimeMode mode() const { return mode_; }

private:
    TimeMode mode_;
    std::optional<std::int64_t> first_, previous_;
};

// "SECONDS.NANOSECONDS" of a signed duration or epoch time ("-0.000001000").
std::string seconds_text(std::int64_t ns);

}  // namespace vdc::dump
