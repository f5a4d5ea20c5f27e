// What a bus can carry: bytes and wire time of one VDC cycle (A_REQUEST, n A_REPLY, B,
// n C_REPLY, D; B triggers C) computed from the real encoders, with real framing overhead.
// Pure arithmetic; tools/vdc_budget prints it.
#pragma once
#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include "vdcbus/protocol/config.hpp"
#include "vdcbus/protocol/error.hpp"

namespace vdc::proto {

enum class BusKind : std::uint8_t { eth, canfd, can };

struct Bus {
    BusKind kind = BusKind::eth;
    double bitrate = 100e6;       // bit/s (Ethernet line rate; CAN nominal/arbitration rate)
    double data_bitrate = 100e6;  // bit/s (CAN FD data phase; = bitrate otherwise)
};

// "ethN" (N Mbit/s, 1-400000: eth100, eth1000), "canfd:ARB/DATA", "can:BITRATE"; CAN rates in
// bit/s with optional k/M suffix (e.g. canfd:1M/5M, can:500k). bad_field on anything else.
Decoded<Bus> parse_bus(std::string_view text);
// The same spelling back (parse_bus reads it): "eth100", "canfd:1000000/5000000", "can:500000".
std::string to_string(const Bus& bus);

// Ethernet: byte times on the wire for one frame carrying a vdc message of `message_bytes`:
// preamble+SFD 8 + header 14 + max(46, message) + FCS 4 + inter-frame gap 12.
constexpr std::size_t eth_wire_bytes(std::size_t message_bytes) {
    return 8 + 14 + (message_bytes < 46 ? 46 : message_bytes) + 4 + 12;
}
// Classic CAN, 11-bit id, worst-case stuffing (Davis, Burns, Bril, Lukkien, "Controller Area
// Network (CAN) schedulability analysis: refuted, revisited and revised", Real-Time Systems
// 35(3), 2007, eq. 1): bits = 8s + 47 + floor((34 + 8s - 1) / 4) for s data bytes
// (34 bits SOF…CRC are stuffed, 13 are not: CRC delimiter, ACK 2, EOF 7, IFS 3).
constexpr std::size_t can_classic_frame_bits(std::size_t s) { return 8 * s + 47 + (34 + 8 * s - 1) / 4; }
// CAN FD, 11-bit id, BRS (ISO 11898-1:2015 frame format), worst case:
// nominal rate: SOF, id 11, RRS, IDE, FDF, res, BRS = 17 bits + floor(16/4) = 4 stuff bits,
//   and CRC delimiter, ACK, ACK delimiter, EOF 7, IFS 3 = 13 bits;
// data rate: ESI, DLC 4, 8s data bits, with the dynamic stuff bits of the whole stuffed
//   region floor((17 + 5 + 8s - 1) / 4) minus the 4 counted above; then stuff count 4 +
//   CRC 17 (s ≤ 16) or 21 with 6 or 7 fixed stuff bits.
struct CanFdBits {
    std::size_t nominal = 0;
    std::size_t data = 0;
};
constexpr CanFdBits canfd_frame_bits(std::size_t s) {
    const std::size_t stuffed = 17 + 5 + 8 * s;
    const std::size_t dyn_stuff = (stuffed - 1) / 4;
    const std::size_t crc = s <= 16 ? 17 : 21;
    const std::size_t fixed_stuff = s <= 16 ? 6 : 7;
    return {17 + 4 + 13, 5 + 8 * s + (dyn_stuff - 4) + 4 + crc + fixed_stuff};
}
double can_frame_us(const Bus& bus, std::size_t data_bytes, bool fd);

struct ExchangeLoad {
    std::size_t frames = 0;
    std::size_t frame_bytes = 0;  // Ethernet: header + padded message; CAN: data bytes
    double wire_us = 0.0;
};

struct Budget {
    Bus bus;
    Profile profile = Profile::compact16;
    std::size_t modules = 0;
    double rate_hz = 0.0;
    double share_limit = 1.0;
    std::size_t tag_bytes = 0;  // the authentication tag every message carries (16 keyed, §3.6)
    std::array<std::size_t, 4> package_bytes{};  // A, B, C, D: one module's package
    ExchangeLoad a_request, a_reply, b, c_reply, d;
    std::size_t frames_per_cycle = 0;
    std::size_t frame_bytes_per_cycle = 0;
    std::size_t wire_bytes_per_cycle = 0;  // Ethernet only: with preamble, FCS, gap
    double wire_us_per_cycle = 0.0;
    double period_us = 0.0;
    double period_share = 0.0;
    std::size_t max_modules_at_rate = 0;  // largest n whose cycle fits share_limit · period
    double max_rate_hz = 0.0;             // share_limit / wire time for `modules`
};

// One cycle's load for n modules (1 … 254; 1 … 126 on CAN) at rate_hz with share_limit of
// the period available to the bus, every message carrying a tag of tag_bytes. Errors:
// bad_module_count, bad_field (rate, share, bus), bad_tag (more than 255 bytes).
Decoded<Budget> compute_budget(const Bus& bus, Profile profile, std::size_t modules, double rate_hz,
                               double share_limit = 1.0, std::size_t tag_bytes = 0);

// The seed's arithmetic (Section IV-B): 8 bits × 40 bytes × 4 packages × n / window.
constexpr double paper_bitrate(std::size_t modules, double window_s) { return 8.0 * 40 * 4 * modules / window_s; }

}  // namespace vdc::proto
