// One libFuzzer target for every decoder. The first byte picks what the rest is fed to:
// 0/1 cyclic decoders (compact16/full32), 2 management decoders, 3 an Ethernet frame,
// 4 a stream of CAN frames into the reassembler, 5 the common header and CAN id mapping.
#include <array>
#include <cstddef>
#include <cstdint>
#include <span>

#include "vdcbus/protocol/can.hpp"
#include "vdcbus/protocol/cyclic.hpp"
#include "vdcbus/protocol/ethernet.hpp"
#include "vdcbus/protocol/management.hpp"

using namespace vdc;
using namespace vdc::proto;

namespace {

void check(bool ok) {
    if (!ok) __builtin_trap();
}

void cyclic(std::span<const std::uint8_t> m, Profile p) {
    ProtocolConfig cfg;
    cfg.profile = p;
    const auto v = decode_message(m);
    if (v.ok()) check(v.value.length <= m.size() && v.value.payload.size() == v.value.header.payload_length);
    (void)decode_a_request(m, cfg);
    (void)decode_a_reply(m, cfg);
    (void)decode_c_reply(m, cfg);
    for (std::uint8_t k : {std::uint8_t(1), std::uint8_t(2), std::uint8_t(43), std::uint8_t(254)}) {
        (void)decode_b_for(m, cfg, k);
        (void)decode_d_for(m, cfg, k);
    }
    std::array<BPackage, 4> b{};
    std::array<DPackage, 4> d{};
    const auto nb = decode_b_all(m, cfg, b);
    if (nb.ok()) check(nb.value >= 1 && nb.value <= kMaxModuleAddress);
    (void)decode_d_all(m, cfg, d);
}

void management(std::span<const std::uint8_t> m) {
    (void)decode_discovery_request(m);
    (void)decode_discovery_reply(m);
    (void)decode_descriptor_read_request(m);
    const auto r = decode_descriptor_read_reply(m);
    if (r.ok()) check(r.value.body.chunk.size() <= kMaxDescriptorChunk && r.value.body.chunk.data() >= m.data() &&
                      r.value.body.chunk.data() + r.value.body.chunk.size() <= m.data() + m.size());
    (void)decode_configure(m);
    (void)decode_state_command(m);
    (void)decode_status_report(m);
}

// Frames as [id_lo, len, data...]: id = 0x100 | id_lo... any 11-bit id from two bytes.
void can_stream(std::span<const std::uint8_t> s) {
    static CanReassembler r;  // static: keeps state across inputs like a long-running master
    std::size_t pos = 0;
    while (pos + 3 <= s.size()) {
        CanFrame f;
        f.id = ((std::uint32_t(s[pos]) << 8) | s[pos + 1]) & kCanSffMask;
        const std::size_t len = s[pos + 2] % 65;
        pos += 3;
        const std::size_t n = len < s.size() - pos ? len : s.size() - pos;
        for (std::size_t i = 0; i < n; ++i) f.data[i] = s[pos + i];
        f.len = static_cast<std::uint8_t>(n);
        pos += n;
        const auto res = r.push(f);
        if (res.status == CanReassembler::Status::complete) {
            check(res.message.size() <= CanReassembler::kSlotBytes);
            cyclic(res.message, Profile::compact16);
            management(res.message);
        }
    }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    if (size < 1) return 0;
    const std::span<const std::uint8_t> rest(data + 1, size - 1);
    switch (data[0] % 6) {
        case 0: cyclic(rest, Profile::compact16); break;
        case 1: cyclic(rest, Profile::full32); break;
        case 2: management(rest); break;
        case 3: {
            const auto h = parse_eth_header(rest, 0x88B5);
            if (h.ok()) {
                cyclic(eth_payload(rest), Profile::compact16);
                management(eth_payload(rest));
            }
            break;
        }
        case 4: can_stream(rest); break;
        case 5: {
            const auto id = can_id_for_message(rest);
            if (id.ok()) check(id.value <= kCanSffMask);
            std::array<CanFrame, kMaxSegments> frames{};
            const auto seg = can_segment(rest, 0x101, (rest.size() & 1) ? CanMode::fd : CanMode::classic, frames);
            if (seg.ok()) {  // segmenting then reassembling gives the bytes back
                CanReassembler r;
                CanReassembler::Result res;
                for (std::size_t i = 0; i < seg.length; ++i) res = r.push(frames[i]);
                check(res.status == CanReassembler::Status::complete && res.message.size() >= rest.size());
                for (std::size_t i = 0; i < rest.size(); ++i) check(res.message[i] == rest[i]);
            }
            break;
        }
    }
    return 0;
}
