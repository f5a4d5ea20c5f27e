// A synthetic capture for the vdc-dump and dissector tests: five compact16 cycles of three
// modules, encoded by the protocol library, with known timestamps and known faults, written
// as a pcap file with libpcap (pcap_open_dead + pcap_dump, nanosecond timestamps).
#pragma once
#include <pcap/pcap.h>

#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "pcap_write.hpp"
#include "vdcbus/protocol/cyclic.hpp"
#include "vdcbus/protocol/ethernet.hpp"

namespace vdc::dumptest {

struct Frame {
    std::int64_t ts_ns = 0;
    std::vector<std::uint8_t> bytes;
    // What was encoded (for value checks); `corrupt` frames had a bit flipped after encoding.
    proto::MsgType type = proto::MsgType::a_request;
    std::uint32_t cycle = 0;
    std::uint8_t address = 0;  // header address (0xFF for master frames)
    std::vector<CommA> a;
    std::vector<CommB> b;
    std::vector<CommC> c;
    std::vector<CommD> d;
    bool corrupt = false;
};

inline Frame make_frame(std::int64_t ts_ns, proto::MsgType type, std::uint32_t cycle, std::uint8_t address) {
    Frame f;
    f.ts_ns = ts_ns;
    f.type = type;
    f.cycle = cycle;
    f.address = address;
    return f;
}

constexpr std::uint32_t kFirstCycle = 100;
constexpr int kCycles = 5;
constexpr int kModules = 3;
constexpr std::int64_t kT0 = 1'700'000'000'000'000'000LL;  // ns
constexpr std::int64_t kPeriod = 1'000'000;                // 1 ms

// Timing (k = cycle index 0..4, a = module address 1..3), all in us after the A request:
//   A reply a: 50·a + k;  B: 200;  C reply a: 200 + 30·a + k;  D: 400 + 10·k.
// Faults: cycle 101 module 2's A reply is missing; cycle 102 module 3's C reply is sent twice;
// cycle 103 module 1's A reply has one payload bit flipped; in cycle 104 module 2's C reply of
// cycle 103 arrives again (stale), and module 3's D is 150 N·m (beyond the 100 N·m full scale:
// saturated).
inline std::vector<Frame> make_scenario() {
    using namespace proto;
    ProtocolConfig cfg;
    const MacAddress master{0x02, 0, 0, 0, 0, 0x01};
    auto mod_mac = [](std::uint8_t a) { return MacAddress{0x02, 0, 0, 0, 1, a}; };
    std::vector<Frame> out;
    auto emit = [&](Frame f, const MacAddress& src, const MacAddress& dst, const Encoded& e,
                    std::vector<std::uint8_t>& buf) {
        if (!e.ok()) throw std::runtime_error("encode failed");
        f.bytes.assign(kEthMaxFrame, 0);
        std::copy(buf.begin(), buf.begin() + static_cast<long>(e.length), f.bytes.begin() + kEthHeaderBytes);
        const Encoded fin = finish_eth_frame(f.bytes, EthHeader{dst, src, cfg.ethertype}, e.length);
        if (!fin.ok()) throw std::runtime_error("frame failed");
        f.bytes.resize(fin.length);
        out.push_back(std::move(f));
    };
    std::vector<std::uint8_t> buf(kEthMaxPayload);
    std::vector<Frame> stale_c;  // module 2's C reply of cycle 103, re-sent in 104
    for (int k = 0; k < kCycles; ++k) {
        const std::uint32_t cyc = kFirstCycle + static_cast<std::uint32_t>(k);
        const std::int64_t t0 = kT0 + k * kPeriod;
        const MessageContext mctx{cyc, 0x1234, 2, {}};
        const MessageContext sctx{cyc, 0x1234, 2, {}};
        {
            Frame f = make_frame(t0, MsgType::a_request, cyc, kBroadcast);
            emit(std::move(f), master, cfg.group_mac, encode_a_request(buf, cfg, mctx, 1, kModules), buf);
        }
        for (std::uint8_t a = 1; a <= kModules; ++a) {
            if (k == 1 && a == 2) continue;  // lost
            Frame f = make_frame(t0 + (50 * a + k) * 1000, MsgType::a_reply, cyc, a);
            CommA v;
            v.joint_position = 0.1 * a + 0.01 * k;
            f.a = {v};
            emit(std::move(f), mod_mac(a), master, encode_a_reply(buf, cfg, sctx, a, kPkgEnabled, v), buf);
            if (k == 3 && a == 1) {
                out.back().bytes[kEthHeaderBytes + 18] ^= 0x10;  // a bit of q's code: the CRC must catch it
                out.back().corrupt = true;
            }
        }
        {
            Frame f = make_frame(t0 + 200 * 1000, MsgType::b, cyc, kBroadcast);
            for (int a = 1; a <= kModules; ++a) {
                CommB v;
                v.velocity << 0.1 * a, -0.05 * k, 0.0, 0.2, 0.0, -0.3 * a;
                v.required_velocity << 0.11 * a, 0.0, 0.02 * k, 0.0, 0.25, -0.31 * a;
                v.required_joint_velocity = 0.5 + 0.1 * a;
                v.gravity_up << 0.0, 0.0, 9.81;
                f.b.push_back(v);
            }
            std::vector<CommB> vals = f.b;
            emit(std::move(f), master, cfg.group_mac, encode_b(buf, cfg, mctx, 1, vals), buf);
        }
        for (std::uint8_t a = 1; a <= kModules; ++a) {
            Frame f = make_frame(t0 + (200 + 30 * a + k) * 1000, MsgType::c_reply, cyc, a);
            CommC v;
            v.required_net_force << 1.5 * a, -2.0, 49.05 + k, 0.5, -1.25 * a, 0.01 * k;
            f.c = {v};
            emit(std::move(f), mod_mac(a), master, encode_c_reply(buf, cfg, sctx, a, kPkgEnabled, v), buf);
            if (k == 2 && a == 3) {  // duplicate, 5 us later
                Frame dup = out.back();
                dup.ts_ns += 5000;
                out.push_back(dup);
            }
            if (k == 3 && a == 2) stale_c.push_back(out.back());
        }
        if (k == 4) {  // the stale C reply, after cycle 104's A request and replies
            Frame st = stale_c.front();
            st.ts_ns = t0 + 300 * 1000;
            out.push_back(st);
        }
        {
            Frame f = make_frame(t0 + (400 + 10 * k) * 1000, MsgType::d, cyc, kBroadcast);
            for (int a = 1; a <= kModules; ++a) {
                CommD v;
                v.projection_torque = (k == 4 && a == 3) ? 150.0 : 2.5 * a - 0.75 * k;
                f.d.push_back(v);
            }
            std::vector<CommD> vals = f.d;
            emit(std::move(f), master, cfg.group_mac, encode_d(buf, cfg, mctx, 1, vals), buf);
        }
    }
    std::stable_sort(out.begin(), out.end(), [](const Frame& x, const Frame& y) { return x.ts_ns < y.ts_ns; });
    return out;
}

// Write frames to a pcap file with libpcap (link type `dlt`, nanosecond timestamps).
inline void write_pcap(const std::string& path, const std::vector<Frame>& frames, int dlt = DLT_EN10MB) {
    write_pcap_records(path, dlt, frames, [](const Frame& f) { return f.bytes; });
}

}  // namespace vdc::dumptest
