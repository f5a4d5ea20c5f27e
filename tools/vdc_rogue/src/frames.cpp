#include "frames.hpp"

#include <algorithm>
#include <array>
#include <cstring>
#include <vector>

#include "vdcbus/core/communication.hpp"
#include "vdcbus/protocol/cyclic.hpp"
#include "vdcbus/protocol/message.hpp"

namespace vdc::rogue {
namespace {

constexpr std::uint16_t kMasterRunning = 2;   // header status bits 0-2 of a running master
constexpr std::uint16_t kModuleEnabled = 2;   // ... of an enabled module

// Tag the message at frame[14..) per `tagging`, then write the Ethernet header and padding.
std::size_t finish(Frame out, std::size_t message, const proto::MacAddress& dst, const proto::MacAddress& src,
                   std::uint16_t ethertype, Tagging tagging, const proto::AuthKey& key) {
    if (tagging == Tagging::wrong_key) {
        const proto::Encoded t = proto::add_auth_tag(out.subspan(proto::kEthHeaderBytes), message, key, src);
        if (!t.ok()) return 0;
        message = t.length;
    }
    const proto::Encoded f = proto::finish_eth_frame(out, proto::EthHeader{dst, src, ethertype}, message);
    return f.ok() ? f.length : 0;
}

}  // namespace

std::size_t garbage_frame(Frame out, const proto::MacAddress& dst, const proto::MacAddress& src,
                          std::uint16_t ethertype, std::size_t length, std::mt19937_64& rng) {
    length = std::clamp(length, proto::kEthMinPayload, proto::kEthMaxPayload);
    if (out.size() < proto::kEthHeaderBytes + length) return 0;
    // Eight bytes a draw: a flood makes 100k of these a second.
    for (std::size_t i = 0; i < length; i += 8) {
        const std::uint64_t r = rng();
        std::memcpy(out.data() + proto::kEthHeaderBytes + i, &r, std::min<std::size_t>(8, length - i));
    }
    const proto::Encoded h = proto::write_eth_header(out, proto::EthHeader{dst, src, ethertype});
    return h.ok() ? proto::kEthHeaderBytes + length : 0;
}

std::size_t a_request_frame(Frame out, const proto::ProtocolConfig& cfg_in, const proto::MacAddress& src,
                            const Stamp& stamp, std::uint8_t count) {
    proto::ProtocolConfig cfg = cfg_in;
    cfg.profile = stamp.profile;
    const proto::MessageContext ctx{stamp.cycle, stamp.session, kMasterRunning, {}};
    const proto::Encoded e = proto::encode_a_request(out.subspan(proto::kEthHeaderBytes), cfg, ctx, 1, count);
    if (!e.ok()) return 0;
    return finish(out, e.length, cfg.group_mac, src, cfg.ethertype, Tagging::none, {});
}

std::size_t b_frame(Frame out, const proto::ProtocolConfig& cfg_in, const proto::MacAddress& src, const Stamp& stamp,
                    std::uint8_t count) {
    proto::ProtocolConfig cfg = cfg_in;
    cfg.profile = stamp.profile;
    const std::vector<CommB> values(count);
    const proto::MessageContext ctx{stamp.cycle, stamp.session, kMasterRunning, {}};
    const proto::Encoded e = proto::encode_b(out.subspan(proto::kEthHeaderBytes), cfg, ctx, 1, values);
    if (!e.ok()) return 0;
    return finish(out, e.length, cfg.group_mac, src, cfg.ethertype, Tagging::none, {});
}

std::size_t d_frame(Frame out, const proto::ProtocolConfig& cfg_in, const proto::MacAddress& src, const Stamp& stamp,
                    std::uint8_t first, std::uint8_t count, double torque, Tagging tagging,
                    const proto::AuthKey& wrong_key) {
    proto::ProtocolConfig cfg = cfg_in;
    cfg.profile = stamp.profile;
    std::vector<CommD> values(count, CommD{torque});
    const proto::MessageContext ctx{stamp.cycle, stamp.session, kMasterRunning, {}};
    const proto::Encoded e = proto::encode_d(out.subspan(proto::kEthHeaderBytes), cfg, ctx, first, values);
    if (!e.ok()) return 0;
    return finish(out, e.length, cfg.group_mac, src, cfg.ethertype, tagging, wrong_key);
}

std::size_t a_reply_frame(Frame out, const proto::ProtocolConfig& cfg_in, const proto::MacAddress& master_mac,
                          const proto::MacAddress& module_mac, const Stamp& stamp, std::uint8_t address, double q,
                          Tagging tagging, const proto::AuthKey& wrong_key) {
    proto::ProtocolConfig cfg = cfg_in;
    cfg.profile = stamp.profile;
    const CommA value{q, stamp.profile == proto::Profile::full32, 0.0};
    const proto::MessageContext ctx{stamp.cycle, stamp.session, kModuleEnabled, {}};
    const proto::Encoded e =
        proto::encode_a_reply(out.subspan(proto::kEthHeaderBytes), cfg, ctx, address, proto::kPkgEnabled, value);
    if (!e.ok()) return 0;
    return finish(out, e.length, master_mac, module_mac, cfg.ethertype, tagging, wrong_key);
}

std::size_t bad_crc_frame(Frame out, const proto::ProtocolConfig& cfg_in, const proto::MacAddress& dst,
                          const proto::MacAddress& src, const Stamp& stamp, std::uint8_t count) {
    proto::ProtocolConfig cfg = cfg_in;
    cfg.profile = stamp.profile;
    std::vector<CommD> values(count, CommD{0.0});
    const proto::MessageContext ctx{stamp.cycle, stamp.session, kMasterRunning, {}};
    const proto::Encoded e = proto::encode_d(out.subspan(proto::kEthHeaderBytes), cfg, ctx, 1, values);
    if (!e.ok()) return 0;
    out[proto::kEthHeaderBytes + e.length - 1] ^= 0x01;  // the CRC's last byte
    const proto::Encoded f = proto::finish_eth_frame(out, proto::EthHeader{dst, src, cfg.ethertype}, e.length);
    return f.ok() ? f.length : 0;
}

std::size_t replayed_frame(Frame out, std::span<const std::uint8_t> recorded, const proto::MacAddress* src) {
    if (recorded.size() < proto::kEthHeaderBytes || recorded.size() > out.size()) return 0;
    std::memcpy(out.data(), recorded.data(), recorded.size());
    if (src != nullptr) std::memcpy(out.data() + 6, src->data(), 6);
    return recorded.size();
}

proto::AuthKey random_key(std::uint8_t id, std::mt19937_64& rng) {
    proto::AuthKey k;
    k.id = static_cast<std::uint8_t>(id & proto::kMaxKeyId);
    for (auto& b : k.bytes) b = static_cast<std::uint8_t>(rng());
    return k;
}

}  // namespace vdc::rogue
