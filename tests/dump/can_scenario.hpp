// A synthetic CAN capture for the vdc-dump and dissector tests: five compact16 cycles of
// three modules as the CAN mapping sends them (docs/protocol.md §6: every B and D message
// carries one module's package, on that module's identifier), encoded by the protocol
// library and cut into segments by proto::can_segment, with known timestamps and optional
// faults; written as pcap (DLT_CAN_SOCKETCAN or DLT_LINUX_SLL, with libpcap's pcap_dump) or
// as a candump -l log.
#pragma once
#include <pcap/pcap.h>

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "pcap_write.hpp"
#include "vdcbus/protocol/can.hpp"
#include "vdcbus/protocol/cyclic.hpp"

namespace vdc::dumptest {

struct CanFrameRec {
    std::int64_t ts_ns = 0;
    proto::CanFrame frame;
    std::uint32_t raw_id = 0;  // with SocketCAN flag bits (extended/remote frames of other traffic)
    // What the segment belongs to (value checks).
    proto::MsgType type = proto::MsgType::a_request;
    std::uint32_t cycle = 0;
    std::uint8_t module = 0;  // the module of the package (A/C sender, B/D destination), 0 for A_REQUEST
    double value = 0;         // A: q, D: torque, C: F_z
};

struct CanFaults {
    bool drop_a_reply_101_m2 = false;           // cycle 101: module 2's A reply never sent
    bool c_reply_102_m3_on_m1_id = false;       // cycle 102: module 3's C reply sent on module 1's identifier
    bool drop_mid_segment_c_103_m1 = false;     // cycle 103: segment 1 of module 1's C reply lost (classic)
    bool drop_last_segment_a_102_m3 = false;    // cycle 102: the last segment of module 3's A reply lost (classic)
};

constexpr std::uint32_t kCanFirstCycle = 200;
constexpr int kCanCycles = 5;
constexpr int kCanModules = 3;
constexpr std::int64_t kCanT0 = 1'702'745'000'000'000'000LL;  // whole microseconds: candump keeps them
constexpr std::int64_t kCanPeriod = 1'000'000;

inline double can_q(int a, int k) { return 0.1 * a + 0.01 * k; }
inline double can_torque(int a, int k) { return 2.5 * a - 0.75 * k; }
inline double can_fz(int a, int k) { return 49.05 + k + a; }

// Timing (k = cycle index, a = module 1..3), us after the A request:
//   A reply a: 50·a + k;  B_a: 200 + 2·a;  C reply a: 230 + 30·a + k;  D_a: 400 + 10·k + a.
// So comm (A request -> last D) = 403 + 10·k us.
inline std::vector<CanFrameRec> make_can_scenario(proto::CanMode mode, const CanFaults& faults = {}) {
    using namespace proto;
    ProtocolConfig cfg;
    std::vector<CanFrameRec> out;
    std::vector<std::uint8_t> buf(1024);
    std::vector<CanFrame> seg(kMaxSegments);
    // `drop`: segment index to leave out (-1 none).
    auto emit = [&](std::int64_t ts, const Encoded& e, MsgType type, std::uint32_t cyc, std::uint8_t module, double value,
                    std::int32_t id_override = -1, int drop = -1, bool drop_last = false) {
        if (!e.ok()) throw std::runtime_error("encode failed");
        const std::span<const std::uint8_t> msg(buf.data(), e.length);
        const auto id = can_id_for_message(msg);
        if (!id.ok()) throw std::runtime_error("no CAN identifier");
        const Encoded s = can_segment(msg, id_override >= 0 ? static_cast<std::uint32_t>(id_override) : id.value, mode, seg);
        if (!s.ok()) throw std::runtime_error("segmenting failed");
        for (std::size_t i = 0; i < s.length; ++i) {
            if (static_cast<int>(i) == drop || (drop_last && i + 1 == s.length)) continue;
            CanFrameRec r;
            r.ts_ns = ts + static_cast<std::int64_t>(i) * 1000;  // segments back to back, 1 us apart
            r.frame = seg[i];
            r.raw_id = seg[i].id;
            r.type = type;
            r.cycle = cyc;
            r.module = module;
            r.value = value;
            out.push_back(r);
        }
    };
    for (int k = 0; k < kCanCycles; ++k) {
        const std::uint32_t cyc = kCanFirstCycle + static_cast<std::uint32_t>(k);
        const std::int64_t t0 = kCanT0 + k * kCanPeriod;
        const MessageContext ctx{cyc, 0x4321, 2, {}};
        emit(t0, encode_a_request(buf, cfg, ctx, 1, kCanModules), MsgType::a_request, cyc, 0, 0);
        for (std::uint8_t a = 1; a <= kCanModules; ++a) {
            if (faults.drop_a_reply_101_m2 && k == 1 && a == 2) continue;
            CommA v;
            v.joint_position = can_q(a, k);
            const bool drop_last = faults.drop_last_segment_a_102_m3 && k == 2 && a == 3;
            emit(t0 + (50 * a + k) * 1000, encode_a_reply(buf, cfg, ctx, a, kPkgEnabled, v), MsgType::a_reply, cyc, a,
                 v.joint_position, -1, -1, drop_last);
        }
        for (std::uint8_t a = 1; a <= kCanModules; ++a) {
            CommB v;
            v.velocity << 0.1 * a, -0.05 * k, 0.0, 0.2, 0.0, -0.3 * a;
            v.required_velocity << 0.11 * a, 0.0, 0.02 * k, 0.0, 0.25, -0.31 * a;
            v.required_joint_velocity = 0.5 + 0.1 * a;
            v.gravity_up << 0.0, 0.0, 9.81;
            const CommB one[1] = {v};
            emit(t0 + (200 + 2 * a) * 1000, encode_b(buf, cfg, ctx, a, one), MsgType::b, cyc, a, v.required_joint_velocity);
        }
        for (std::uint8_t a = 1; a <= kCanModules; ++a) {
            CommC v;
            v.required_net_force << 1.5 * a, -2.0, can_fz(a, k), 0.5, -1.25 * a, 0.01 * k;
            const bool liar = faults.c_reply_102_m3_on_m1_id && k == 2 && a == 3;
            const int drop = faults.drop_mid_segment_c_103_m1 && k == 3 && a == 1 ? 1 : -1;
            emit(t0 + (230 + 30 * a + k) * 1000, encode_c_reply(buf, cfg, ctx, a, kPkgEnabled, v), MsgType::c_reply, cyc, a,
                 can_fz(a, k), liar ? static_cast<std::int32_t>(can_id(CanFunction::c_reply, 1)) : -1, drop);
        }
        for (std::uint8_t a = 1; a <= kCanModules; ++a) {
            CommD v;
            v.projection_torque = can_torque(a, k);
            const CommD one[1] = {v};
            emit(t0 + (400 + 10 * k + a) * 1000, encode_d(buf, cfg, ctx, a, one), MsgType::d, cyc, a, v.projection_torque);
        }
    }
    // Segments of different identifiers interleave (classic B and D); the capture is in time order.
    std::stable_sort(out.begin(), out.end(), [](const CanFrameRec& x, const CanFrameRec& y) { return x.ts_ns < y.ts_ns; });
    return out;
}

// The SocketCAN header of LINKTYPE_CAN_SOCKETCAN / the cooked captures: can_id (big-endian in
// DLT_CAN_SOCKETCAN, host order after an SLL header), len, flags (CANFD_FDF 0x04 | BRS 0x01),
// two reserved bytes, the data padded to 8 (classic) or 64 (FD) bytes.
inline std::vector<std::uint8_t> socketcan_bytes(const CanFrameRec& r, bool big_endian) {
    const bool fd = (r.frame.flags & proto::kCanFlagFd) != 0;
    std::vector<std::uint8_t> b(8 + (fd ? 64 : 8), 0);
    const std::uint32_t id = r.raw_id;
    if (big_endian) {
        for (int i = 0; i < 4; ++i) b[static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(id >> (24 - 8 * i));
    } else {
        std::memcpy(b.data(), &id, 4);
    }
    b[4] = r.frame.len;
    b[5] = fd ? static_cast<std::uint8_t>(0x04 | ((r.frame.flags & proto::kCanFlagBrs) ? 0x01 : 0)) : 0;
    std::copy_n(r.frame.data.begin(), r.frame.len, b.begin() + 8);
    return b;
}

// dlt: 227 (DLT_CAN_SOCKETCAN) or 113 (DLT_LINUX_SLL, as tcpdump -i any writes: protocol
// 0x000C CAN / 0x000D CAN FD, ARPHRD_CAN 280) or 276 (DLT_LINUX_SLL2).
inline void write_can_pcap(const std::string& path, const std::vector<CanFrameRec>& frames, int dlt) {
    write_pcap_records(path, dlt, frames, [dlt](const CanFrameRec& f) {
        std::vector<std::uint8_t> rec;
        const bool fd = (f.frame.flags & proto::kCanFlagFd) != 0;
        const std::uint16_t proto_ = fd ? 0x000D : 0x000C;
        if (dlt == 113) {
            rec = {0, 0, 0x01, 0x18, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, static_cast<std::uint8_t>(proto_ >> 8),
                   static_cast<std::uint8_t>(proto_)};  // pkttype host, hatype 280, no address
        } else if (dlt == 276) {
            rec = {static_cast<std::uint8_t>(proto_ >> 8), static_cast<std::uint8_t>(proto_), 0, 0, 0, 0, 0, 3, 0x01, 0x18,
                   0, 0, 0, 0, 0, 0, 0, 0, 0, 0};  // protocol, reserved, ifindex 3, hatype 280, pkttype, halen 0
        }
        const auto can = socketcan_bytes(f, dlt == 227);
        rec.insert(rec.end(), can.begin(), can.end());
        return rec;
    });
}

// The frame as candump -l writes it: "(SEC.USEC) IF ID#DATA" or "ID##FDATA" (FD, flags nibble).
inline std::string candump_line(const CanFrameRec& f, const std::string& iface = "vcan0") {
    char b[256];
    const auto ts = f.ts_ns;
    std::snprintf(b, sizeof b, "(%010lld.%06lld) %s ", static_cast<long long>(ts / 1'000'000'000),
                  static_cast<long long>(ts % 1'000'000'000 / 1000), iface.c_str());
    std::string s = b;
    if (f.raw_id & 0x80000000u) std::snprintf(b, sizeof b, "%08X#", f.raw_id & 0x1FFFFFFFu);
    else std::snprintf(b, sizeof b, "%03X#", f.raw_id & 0x7FFu);
    s += b;
    if (f.frame.flags & proto::kCanFlagFd) {
        std::snprintf(b, sizeof b, "#%X", (f.frame.flags & proto::kCanFlagBrs) ? 1 : 0);
        s += b;
    }
    for (int i = 0; i < f.frame.len; ++i) {
        std::snprintf(b, sizeof b, "%02X", f.frame.data[static_cast<std::size_t>(i)]);
        s += b;
    }
    return s;
}

inline void write_candump(const std::string& path, const std::vector<CanFrameRec>& frames) {
    std::ofstream o(path);
    for (const auto& f : frames) o << candump_line(f) << '\n';
}

}  // namespace vdc::dumptest
