#include "vdcbus/protocol/budget.hpp"

#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "vdcbus/protocol/can.hpp"
#include "vdcbus/protocol/cyclic.hpp"
#include "vdcbus/protocol/ethernet.hpp"

namespace vdc::proto {
namespace {

bool parse_rate(std::string_view s, double& out) {
    if (s.empty() || s.size() > 32) return false;
    double mult = 1.0;
    if (s.back() == 'k' || s.back() == 'K') { mult = 1e3; s.remove_suffix(1); }
    else if (s.back() == 'M' || s.back() == 'm') { mult = 1e6; s.remove_suffix(1); }
    if (s.empty()) return false;
    char buf[40];
    s.copy(buf, s.size());
    buf[s.size()] = '\0';
    char* end = nullptr;
    const double v = std::strtod(buf, &end);
    if (end != buf + s.size() || !std::isfinite(v) || v <= 0.0) return false;
    out = v * mult;
    return true;
}

// Load of one message of `bytes` on the bus.
void add_message(const Bus& bus, std::size_t bytes, ExchangeLoad& x) {
    if (bus.kind == BusKind::eth) {
        x.frames += 1;
        x.frame_bytes += eth_frame_length(bytes);
        x.wire_us += static_cast<double>(eth_wire_bytes(bytes)) * 8.0 / bus.bitrate * 1e6;
        return;
    }
    // CAN: cut the message exactly as the transport does and time every frame.
    std::array<std::uint8_t, CanReassembler::kSlotBytes> zeros{};
    std::array<CanFrame, kMaxSegments> frames{};
    const bool fd = bus.kind == BusKind::canfd;
    const Encoded seg = can_segment(std::span<const std::uint8_t>(zeros.data(), bytes), 0, fd ? CanMode::fd : CanMode::classic, frames);
    for (std::size_t i = 0; i < seg.length; ++i) {
        x.frames += 1;
        x.frame_bytes += frames[i].len;
        x.wire_us += can_frame_us(bus, frames[i].len, fd);
    }
}

struct Cycle {
    std::array<std::size_t, 4> package_bytes{};
    ExchangeLoad a_request, a_reply, b, c_reply, d;
    Error error = Error::ok;
};

// Encode one cycle's messages with neutral values and account for each.
Cycle cycle_load(const Bus& bus, Profile profile, std::size_t n, std::size_t tag_bytes) {
    Cycle c;
    ProtocolConfig cfg;
    cfg.profile = profile;
    static const std::array<std::uint8_t, 255> kTag{};  // every message carries a tag of this length
    const MessageContext ctx{0, 0, 0, std::span<const std::uint8_t>(kTag.data(), tag_bytes)};
    std::array<std::uint8_t, kEthMaxPayload> buf{};
    const bool can = bus.kind != BusKind::eth;
    c.package_bytes = {package_bytes(Exchange::A, profile), package_bytes(Exchange::B, profile),
                       package_bytes(Exchange::C, profile), package_bytes(Exchange::D, profile)};

    const Encoded areq = encode_a_request(buf, cfg, ctx, 1, static_cast<std::uint8_t>(n));
    if (!areq.ok()) { c.error = areq.error; return c; }
    add_message(bus, areq.length, c.a_request);

    const std::array<CommB, 1> b_one{};
    const std::array<CommD, 1> d_one{};
    std::array<CommB, kMaxModuleAddress> b_all{};
    std::array<CommD, kMaxModuleAddress> d_all{};
    for (std::size_t k = 1; k <= n; ++k) {
        const auto addr = static_cast<std::uint8_t>(k);
        const Encoded a = encode_a_reply(buf, cfg, ctx, addr, 0, CommA{});
        const Encoded cr = encode_c_reply(buf, cfg, ctx, addr, 0, CommC{});
        if (!a.ok() || !cr.ok()) { c.error = a.ok() ? cr.error : a.error; return c; }
        add_message(bus, a.length, c.a_reply);
        add_message(bus, cr.length, c.c_reply);
        if (can) {  // one B and one D message per module (docs/protocol.md §6.1)
            const Encoded b = encode_b(buf, cfg, ctx, addr, b_one);
            const Encoded d = encode_d(buf, cfg, ctx, addr, d_one);
            if (!b.ok() || !d.ok()) { c.error = b.ok() ? d.error : b.error; return c; }
            add_message(bus, b.length, c.b);
            add_message(bus, d.length, c.d);
        }
    }
    if (!can) {  // B and D split across frames past the MTU
        const std::size_t per_b = max_packages_per_message(Exchange::B, profile, tag_bytes, kEthMaxPayload);
        const std::size_t per_d = max_packages_per_message(Exchange::D, profile, tag_bytes, kEthMaxPayload);
        for (std::size_t first = 1; first <= n; first += per_b) {
            const std::size_t cnt = n - first + 1 < per_b ? n - first + 1 : per_b;
            const Encoded b = encode_b(buf, cfg, ctx, static_cast<std::uint8_t>(first), std::span<const CommB>(b_all.data(), cnt));
            if (!b.ok()) { c.error = b.error; return c; }
            add_message(bus, b.length, c.b);
        }
        for (std::size_t first = 1; first <= n; first += per_d) {
            const std::size_t cnt = n - first + 1 < per_d ? n - first + 1 : per_d;
            const Encoded d = encode_d(buf, cfg, ctx, static_cast<std::uint8_t>(first), std::span<const CommD>(d_all.data(), cnt));
            if (!d.ok()) { c.error = d.error; return c; }
            add_message(bus, d.length, c.d);
        }
    }
    return c;
}

double total_us(const Cycle& c) {
    return c.a_request.wire_us + c.a_reply.wire_us + c.b.wire_us + c.c_reply.wire_us + c.d.wire_us;
}

}  // namespace

Decoded<Bus> parse_bus(std::string_view t) {
    Decoded<Bus> r;
    // ethN: N Mbit/s, a whole number 1-400000 (eth100, eth1000, eth10000 for a 10G link).
    if (t.substr(0, 3) == "eth" && t.size() > 3 && t.size() <= 9) {
        double mbit = 0;
        for (const char c : t.substr(3)) {
            if (c < '0' || c > '9') { r.error = Error::bad_field; return r; }
            mbit = mbit * 10 + (c - '0');
        }
        if (mbit < 1 || mbit > 400000) { r.error = Error::bad_field; return r; }
        r.value = {BusKind::eth, mbit * 1e6, mbit * 1e6};
        return r;
    }
    if (t.substr(0, 4) == "can:") {
        double rate = 0;
        if (!parse_rate(t.substr(4), rate) || rate > 1e6) { r.error = Error::bad_field; return r; }
        r.value = {BusKind::can, rate, rate};
        return r;
    }
    if (t.substr(0, 6) == "canfd:") {
        const std::string_view rest = t.substr(6);
        const std::size_t slash = rest.find('/');
        double arb = 0, data = 0;
        if (slash == std::string_view::npos || !parse_rate(rest.substr(0, slash), arb) ||
            !parse_rate(rest.substr(slash + 1), data) || arb > 1e6 || data > 12e6 || data < arb) {
            r.error = Error::bad_field;
            return r;
        }
        r.value = {BusKind::canfd, arb, data};
        return r;
    }
    r.error = Error::bad_field;
    return r;
}

std::string to_string(const Bus& b) {
    char s[64];
    switch (b.kind) {
        case BusKind::eth: std::snprintf(s, sizeof s, "eth%.0f", b.bitrate / 1e6); break;
        case BusKind::canfd: std::snprintf(s, sizeof s, "canfd:%.0f/%.0f", b.bitrate, b.data_bitrate); break;
        case BusKind::can: std::snprintf(s, sizeof s, "can:%.0f", b.bitrate); break;
    }
    return s;
}

double can_frame_us(const Bus& bus, std::size_t data_bytes, bool fd) {
    if (!fd) return static_cast<double>(can_classic_frame_bits(data_bytes)) / bus.bitrate * 1e6;
    const CanFdBits b = canfd_frame_bits(data_bytes);
    return (static_cast<double>(b.nominal) / bus.bitrate + static_cast<double>(b.data) / bus.data_bitrate) * 1e6;
}

Decoded<Budget> compute_budget(const Bus& bus, Profile profile, std::size_t modules, double rate_hz, double share_limit,
                               std::size_t tag_bytes) {
    Decoded<Budget> r;
    if (tag_bytes > 255) { r.error = Error::bad_tag; return r; }
    const std::size_t max_n = bus.kind == BusKind::eth ? kMaxModuleAddress : kCanMaxNode;
    if (modules < 1 || modules > max_n) { r.error = Error::bad_module_count; return r; }
    if (!std::isfinite(rate_hz) || rate_hz <= 0 || !std::isfinite(share_limit) || share_limit <= 0 || share_limit > 1 ||
        !(bus.bitrate > 0) || !(bus.data_bitrate > 0)) {
        r.error = Error::bad_field;
        return r;
    }
    const Cycle c = cycle_load(bus, profile, modules, tag_bytes);
    if (c.error != Error::ok) { r.error = c.error; return r; }
    Budget& b = r.value;
    b.bus = bus;
    b.profile = profile;
    b.modules = modules;
    b.rate_hz = rate_hz;
    b.share_limit = share_limit;
    b.tag_bytes = tag_bytes;
    b.package_bytes = c.package_bytes;
    b.a_request = c.a_request;
    b.a_reply = c.a_reply;
    b.b = c.b;
    b.c_reply = c.c_reply;
    b.d = c.d;
    for (const ExchangeLoad* x : {&b.a_request, &b.a_reply, &b.b, &b.c_reply, &b.d}) {
        b.frames_per_cycle += x->frames;
        b.frame_bytes_per_cycle += x->frame_bytes;
    }
    if (bus.kind == BusKind::eth)
        b.wire_bytes_per_cycle = static_cast<std::size_t>(std::llround(total_us(c) * 1e-6 * bus.bitrate / 8.0));
    b.wire_us_per_cycle = total_us(c);
    b.period_us = 1e6 / rate_hz;
    b.period_share = b.wire_us_per_cycle / b.period_us;
    b.max_rate_hz = share_limit * 1e6 / b.wire_us_per_cycle;
    // Wire time grows with n, so scan up until the cycle no longer fits.
    const double budget_us = share_limit * b.period_us;
    for (std::size_t n = 1; n <= max_n; ++n) {
        if (total_us(cycle_load(bus, profile, n, tag_bytes)) > budget_us) break;
        b.max_modules_at_rate = n;
    }
    return r;
}

}  // namespace vdc::proto
