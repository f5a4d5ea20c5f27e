// The impairment SPEC of vdc-impair and vdc-hil --impair: comma-separated KEY=VALUE items, e.g.
// "drop=5%", "delay=200us,jitter=100us", "dup=1%,corrupt=0.1%". Pure: no I/O, no clock.
//   drop=P%     the frame is not forwarded, with probability P
//   dup=P%      the frame is forwarded twice (the copy right after it)
//   reorder=P%  the frame is held back and sent right after the next frame of its direction
//   corrupt=P%  one random bit of the payload after the 14-byte Ethernet header is flipped
//   delay=T     every frame leaves T after it arrived (T with a unit: us, ms or s)
//   jitter=T    uniform in [delay - T, delay + T]; needs delay, T <= delay
// P is a decimal in [0, 100] ('%' optional); T a decimal in [0, 1 s]. Each key at most once.
#pragma once
#include <cstdint>
#include <stdexcept>
#include <string>
#include <string_view>

namespace vdc::impair {

struct ImpairSpec {
    double drop_pct = 0.0;
    double dup_pct = 0.0;
    double reorder_pct = 0.0;
    double corrupt_pct = 0.0;
    std::int64_t delay_ns = 0;
    std::int64_t jitter_ns = 0;

    bool operator==(const ImpairSpec&) const = default;
    // No impairment at all: every frame forwarded at once, unchanged.
    bool none() const noexcept { return *this == ImpairSpec{}; }
    // Only drop (the one impairment a filter such as nftables could do alone).
    bool drop_only() const noexcept;
};

// A SPEC the grammar refuses; what() names the item, the key and the allowed range.
struct SpecError : std::invalid_argument {
    using std::invalid_argument::invalid_argument;
};

inline constexpr std::int64_t kMaxDelayNs = 1'000'000'000;  // 1 s: beyond it a bus is gone, not late

// Parses SPEC (see above); throws SpecError. An empty SPEC is refused.
ImpairSpec parse_spec(std::string_view spec);

// The canonical text of a spec ("drop=5%,delay=200us"; "none" when nothing is impaired):
// parse_spec(to_string(s)) == s for every spec parse_spec returns.
std::string to_string(const ImpairSpec& s);

// The grammar as --help shows it.
std::string spec_grammar();

}  // namespace vdc::impair
