// One thing that happened to the arm's modules while it ran: the records of the JSON summary's
// "events" (docs/master.md, "Recovery"). Made on the real-time thread (a hold, a replacement,
// a resume), so every text is a fixed-size array: recording one allocates nothing.
#pragma once
#include <array>
#include <cstddef>
#include <cstdint>
#include <ostream>
#include <string>
#include <string_view>

#include <fmt/format.h>

namespace vdc::master {

// Text of at most N - 1 bytes, kept inline (trivially copyable: it goes through rt::SpscRing).
// A text that does not fit is cut and ends in "..." so a reader sees it was cut.
template <std::size_t N>
struct FixedText {
    static_assert(N > 4 && N <= 65535);
    std::array<char, N> chars{};
    std::uint16_t length = 0;

    FixedText() = default;
    FixedText(std::string_view s) noexcept { assign(s); }  // NOLINT: used like a string
    FixedText& operator=(std::string_view s) noexcept {
        assign(s);
        return *this;
    }
    void assign(std::string_view s) noexcept {
        length = 0;
        append(s);
    }
    void append(std::string_view s) noexcept { format("{}", s); }
    // Appends fmt::format(f, args...), cut (and marked) at the capacity.
    template <class... A>
    void format(fmt::format_string<A...> f, A&&... args) noexcept {
        const std::size_t room = N - 1 - length;
        const auto r = fmt::format_to_n(chars.data() + length, room, f, std::forward<A>(args)...);
        if (r.size > room) {
            length = static_cast<std::uint16_t>(N - 1);
            for (std::size_t i = N - 4; i < N - 1; ++i) chars[i] = '.';
        } else {
            length = static_cast<std::uint16_t>(length + r.size);
        }
        chars[length] = '\0';
    }
    bool truncated() const noexcept { return length == N - 1 && view().ends_with("..."); }
    std::string_view view() const noexcept { return {chars.data(), length}; }
    operator std::string_view() const noexcept { return view(); }  // NOLINT
    std::string str() const { return std::string(view()); }
    const char* c_str() const noexcept { return chars.data(); }
    bool empty() const noexcept { return length == 0; }
    std::size_t size() const noexcept { return length; }
    std::size_t find(std::string_view s) const noexcept { return view().find(s); }
    friend bool operator==(const FixedText& a, std::string_view b) noexcept { return a.view() == b; }
    friend std::ostream& operator<<(std::ostream& o, const FixedText& t) { return o << t.view(); }
};

// The sizes: names and serials as the protocol carries them (DISCOVERY_REPLY's fixed_text);
// a reason as long as any of the master's messages.
constexpr std::size_t kNameBytes = 32 + 1;
constexpr std::size_t kSerialBytes = 16 + 1;
constexpr std::size_t kReasonBytes = 512;
constexpr std::size_t kFieldKeyBytes = 64;
constexpr std::size_t kFieldValueBytes = 64;

enum class RecoveryKind : std::uint8_t {
    hold,                  // a module was lost or faulted: every module stopped, the bus kept alive
    replacement_refused,   // a module offered for the vacant position does not fit it
    replacement_accepted,  // it does, and was configured into the session
    resumed,               // every position filled and enabled again: the arm runs
};
const char* to_string(RecoveryKind k);

struct RecoveryEvent {
    RecoveryKind kind = RecoveryKind::hold;
    std::int64_t t_ns = 0;    // the node's time (vdc-master: CLOCK_MONOTONIC, rt::now_ns)
    std::uint64_t cycle = 0;  // cycles run so far (the CSV's cycle column)
    int module = -1;          // 0-based chain position, -1 for the whole arm
    FixedText<kNameBytes> module_name;
    FixedText<kReasonBytes> reason;
    FixedText<kSerialBytes> serial_before, serial_after;  // replacement_accepted
    // replacement_refused: the first field that differs
    FixedText<kFieldKeyBytes> field;
    FixedText<kFieldValueBytes> expected, got;
};

}  // namespace vdc::master

template <std::size_t N>
struct fmt::formatter<vdc::master::FixedText<N>> : fmt::formatter<std::string_view> {
    auto format(const vdc::master::FixedText<N>& t, fmt::format_context& ctx) const {
        return fmt::formatter<std::string_view>::format(t.view(), ctx);
    }
};
