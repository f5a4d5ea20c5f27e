#include "vdcbus/master/bus_budget.hpp"

#include <cmath>
#include <cstdio>

namespace vdc::master {

namespace {
std::string rate_text(double bps) {
    char b[32];
    if (bps >= 1e6) std::snprintf(b, sizeof b, "%gM", bps / 1e6);
    else std::snprintf(b, sizeof b, "%gk", bps / 1e3);
    return b;
}
std::string fmt(const char* f, double v) {
    char b[48];
    std::snprintf(b, sizeof b, f, v);
    return b;
}
}  // namespace

std::string bus_text(const proto::Bus& bus) {
    switch (bus.kind) {
        case proto::BusKind::eth: return "Ethernet " + fmt("%g", bus.bitrate / 1e6) + " Mbit/s";
        case proto::BusKind::canfd: return "CAN FD " + rate_text(bus.bitrate) + "/" + rate_text(bus.data_bitrate) + " bit/s";
        case proto::BusKind::can: return "CAN " + rate_text(bus.bitrate) + " bit/s";
    }
    return "?";
}

namespace {
struct Need {
    double a_us = 0.0, cycle_us = 0.0;
};
std::optional<Need> need(const proto::Bus& bus, proto::Profile profile, std::size_t modules, double rate_hz) {
    const proto::Decoded<proto::Budget> b = proto::compute_budget(bus, profile, modules, rate_hz);
    if (!b.ok()) return std::nullopt;
    return Need{b.value.a_request.wire_us + b.value.a_reply.wire_us, b.value.wire_us_per_cycle};
}
}  // namespace

std::optional<std::string> bus_cannot_carry(const proto::Bus& bus, proto::Profile profile, std::size_t modules,
                                            double rate_hz, double a_share, double c_share) {
    const std::optional<Need> n = need(bus, profile, modules, rate_hz);
    if (!n)
        return std::to_string(modules) + " modules at " + fmt("%g", rate_hz) + " Hz: not a cycle " + bus_text(bus) +
               " can carry (" + (bus.kind == proto::BusKind::eth ? "1-254" : "1-126") + " modules)";
    const double period_us = 1e6 / rate_hz;
    const auto fits = [&](const Need& x) { return x.a_us <= a_share * period_us && x.cycle_us <= c_share * period_us; };
    if (fits(*n)) return std::nullopt;
    // The highest rate for this count (both limits scale with the period), and the largest count
    // at this rate (the load grows with the count).
    const double max_rate = std::min(c_share * 1e6 / n->cycle_us, a_share * 1e6 / n->a_us);
    std::size_t most = 0;
    for (std::size_t k = 1; k < modules; ++k) {
        const std::optional<Need> x = need(bus, profile, k, rate_hz);
        if (!x || !fits(*x)) break;
        most = k;
    }
    return std::to_string(modules) + " modules at " + fmt("%g", rate_hz) + " Hz need " + fmt("%.1f", n->cycle_us) +
           " us of the bus per cycle (the A exchange " + fmt("%.1f", n->a_us) + " us) on " + bus_text(bus) +
           "; the master gives the exchanges " + fmt("%.1f", c_share * period_us) + " us (--c-deadline " +
           fmt("%g", c_share) + " of the " + fmt("%.1f", period_us) + " us period; the A exchange " +
           fmt("%.1f", a_share * period_us) + " us, --a-deadline " + fmt("%g", a_share) + "). At " +
           fmt("%g", rate_hz) + " Hz at most " + std::to_string(most) + " modules fit; " + std::to_string(modules) +
           " modules fit up to " + fmt("%.0f", std::floor(max_rate)) + " Hz (vdc-budget --bus " + proto::to_string(bus) +
           " --modules " + std::to_string(modules) + " --rate " + fmt("%g", rate_hz) + " --profile " +
           std::string(proto::to_string(profile)) + " --share " + fmt("%g", c_share) + ")";
}

}  // namespace vdc::master
