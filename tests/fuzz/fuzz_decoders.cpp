// One libFuzzer target for every decoder, each in both forms (byte span and MessageView), which
// must agree. The first byte picks what the rest is fed to:
// 0/1 cyclic decoders (compact16/full32), 2 management decoders, 3 an Ethernet frame,
// 4 a stream of CAN frames into the reassembler, 5 the common header and CAN id mapping,
// 6 the keyed tag: any message checks without a fault, and one tagged here (with or without a
// nonce trailer, with the bus key or a session key) and then altered (CRC made right again)
// never checks, so it never reaches the payload decoders.
#include <array>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <span>

#include "vdcbus/protocol/auth.hpp"
#include "vdcbus/protocol/can.hpp"
#include "vdcbus/protocol/crc32c.hpp"
#include "vdcbus/protocol/cyclic.hpp"
#include "vdcbus/protocol/ethernet.hpp"
#include "vdcbus/protocol/management.hpp"

using namespace vdc;
using namespace vdc::proto;

namespace {

void check(bool ok) {
    if (!ok) __builtin_trap();
}

// Bitwise equality: a NaN from a full32 field must come out of both forms with the same bits.
bool same(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }
template <class V>
bool same_vec(const V& a, const V& b) {
    for (int i = 0; i < a.size(); ++i)
        if (!same(a[i], b[i])) return false;
    return true;
}
bool same(const Header& a, const Header& b) {
    return a.version == b.version && a.type == b.type && a.flags == b.flags && a.address == b.address &&
           a.cycle == b.cycle && a.session == b.session && a.status == b.status &&
           a.payload_length == b.payload_length && a.profile == b.profile && a.tag_length == b.tag_length;
}
bool same(const CommA& a, const CommA& b) {
    return same(a.joint_position, b.joint_position) && a.has_joint_velocity == b.has_joint_velocity &&
           same(a.joint_velocity, b.joint_velocity);
}
bool same(const CommB& a, const CommB& b) {
    return same_vec(a.velocity, b.velocity) && same_vec(a.required_velocity, b.required_velocity) &&
           same(a.required_joint_velocity, b.required_joint_velocity) && same_vec(a.gravity_up, b.gravity_up) &&
           a.has_required_acceleration == b.has_required_acceleration &&
           same_vec(a.required_acceleration, b.required_acceleration) &&
           same(a.required_joint_acceleration, b.required_joint_acceleration);
}
bool same(const CommC& a, const CommC& b) { return same_vec(a.required_net_force, b.required_net_force); }
bool same(const CommD& a, const CommD& b) { return same(a.projection_torque, b.projection_torque); }
bool same(const JointTorqueCommand& a, const JointTorqueCommand& b) { return same(a.joint_torque, b.joint_torque); }
// A package-carrying result (AReply, BPackage, CReply, DPackage, DJointTorque).
template <class P>
bool same_package(const P& a, const P& b) {
    return same(a.header, b.header) && a.address == b.address && a.status == b.status && same(a.value, b.value);
}

// Every typed decoder has a byte-span form and a MessageView form; they must agree. When
// decode_message fails, the byte form must fail with its error (the view form has no input).
template <class FromBytes, class FromView, class Same>
void agree(const Decoded<MessageView>& v, FromBytes from_bytes, FromView from_view, Same same_value) {
    const auto x = from_bytes();
    if (!v.ok()) {
        check(x.error == v.error);
        return;
    }
    const auto y = from_view(v.value);
    check(x.error == y.error);
    if (x.ok()) check(same_value(x.value, y.value));
}

void cyclic(std::span<const std::uint8_t> m, Profile p) {
    ProtocolConfig cfg;
    cfg.profile = p;
    const auto v = decode_message(m);
    if (v.ok()) check(v.value.length <= m.size() && v.value.payload.size() == v.value.header.payload_length);
    const auto pkg = [](const auto& a, const auto& b) { return same_package(a, b); };
    agree(v, [&] { return decode_a_request(m, cfg); }, [&](const MessageView& w) { return decode_a_request(w, cfg); },
          [](const ARequest& a, const ARequest& b) { return same(a.header, b.header) && a.first == b.first && a.count == b.count; });
    agree(v, [&] { return decode_a_reply(m, cfg); }, [&](const MessageView& w) { return decode_a_reply(w, cfg); }, pkg);
    agree(v, [&] { return decode_c_reply(m, cfg); }, [&](const MessageView& w) { return decode_c_reply(w, cfg); }, pkg);
    for (std::uint8_t k : {std::uint8_t(1), std::uint8_t(2), std::uint8_t(43), std::uint8_t(254)}) {
        agree(v, [&] { return decode_b_for(m, cfg, k); }, [&](const MessageView& w) { return decode_b_for(w, cfg, k); }, pkg);
        agree(v, [&] { return decode_d_for(m, cfg, k); }, [&](const MessageView& w) { return decode_d_for(w, cfg, k); }, pkg);
        agree(v, [&] { return decode_d_joint_torque_for(m, cfg, k); },
              [&](const MessageView& w) { return decode_d_joint_torque_for(w, cfg, k); }, pkg);
        // The two readings of one D package are the same number.
        const auto d = decode_d_for(m, cfg, k);
        const auto t = decode_d_joint_torque_for(m, cfg, k);
        check(d.error == t.error);
        if (d.ok()) check(same(d.value.value.projection_torque, t.value.value.joint_torque));
    }
    std::array<BPackage, 4> b1{}, b2{};
    std::array<DPackage, 4> d1{}, d2{};
    const auto all = [](const auto& o1, const auto& o2) {
        return [&o1, &o2](std::size_t n1, std::size_t n2) {
            if (n1 != n2) return false;
            for (std::size_t j = 0; j < n1 && j < o1.size(); ++j)
                if (!same_package(o1[j], o2[j])) return false;
            return true;
        };
    };
    agree(v, [&] { return decode_b_all(m, cfg, b1); }, [&](const MessageView& w) { return decode_b_all(w, cfg, b2); },
          all(b1, b2));
    agree(v, [&] { return decode_d_all(m, cfg, d1); }, [&](const MessageView& w) { return decode_d_all(w, cfg, d2); },
          all(d1, d2));
    const auto nb = decode_b_all(m, cfg, b1);
    if (nb.ok()) check(nb.value >= 1 && nb.value <= kMaxModuleAddress);
}

void management(std::span<const std::uint8_t> m) {
    const auto v = decode_message(m);
    const auto hdr = [](const auto& a, const auto& b) { return same(a.header, b.header); };
    agree(v, [&] { return decode_discovery_request(m); }, [](const MessageView& w) { return decode_discovery_request(w); },
          hdr);
    agree(v, [&] { return decode_discovery_reply(m); }, [](const MessageView& w) { return decode_discovery_reply(w); },
          [](const auto& a, const auto& b) {
              return same(a.header, b.header) && a.body.name == b.body.name && a.body.serial == b.body.serial &&
                     a.body.descriptor_length == b.body.descriptor_length &&
                     a.body.descriptor_hash == b.body.descriptor_hash && a.body.state == b.body.state;
          });
    agree(v, [&] { return decode_descriptor_read_request(m); },
          [](const MessageView& w) { return decode_descriptor_read_request(w); }, [](const auto& a, const auto& b) {
              return same(a.header, b.header) && a.body.offset == b.body.offset && a.body.length == b.body.length;
          });
    agree(v, [&] { return decode_descriptor_read_reply(m); },
          [](const MessageView& w) { return decode_descriptor_read_reply(w); }, [](const auto& a, const auto& b) {
              return same(a.header, b.header) && a.body.offset == b.body.offset &&
                     a.body.total_length == b.body.total_length && a.body.chunk.data() == b.body.chunk.data() &&
                     a.body.chunk.size() == b.body.chunk.size();
          });
    agree(v, [&] { return decode_configure(m); }, [](const MessageView& w) { return decode_configure(w); },
          [](const auto& a, const auto& b) {
              const WireScales &x = a.body.scales, &y = b.body.scales;
              return same(a.header, b.header) && a.body.address == b.body.address && a.body.profile == b.body.profile &&
                     a.body.session == b.body.session && a.body.cycle_rate_hz == b.body.cycle_rate_hz &&
                     same(x.position, y.position) && same(x.torque, y.torque) && same(x.force, y.force);
          });
    agree(v, [&] { return decode_state_command(m); }, [](const MessageView& w) { return decode_state_command(w); },
          [](const auto& a, const auto& b) { return same(a.header, b.header) && a.body == b.body; });
    agree(v, [&] { return decode_status_report(m); }, [](const MessageView& w) { return decode_status_report(w); },
          [](const auto& a, const auto& b) {
              return same(a.header, b.header) && a.body.state == b.body.state && a.body.reason == b.body.reason &&
                     a.body.result == b.body.result && a.body.fault_bits == b.body.fault_bits &&
                     a.body.saturation_count == b.body.saturation_count;
          });
    agree(v, [&] { return decode_diagnostics_request(m); },
          [](const MessageView& w) { return decode_diagnostics_request(w); },
          [](const auto& a, const auto& b) { return same(a.header, b.header); });
    agree(v, [&] { return decode_diagnostics_reply(m); }, [](const MessageView& w) { return decode_diagnostics_reply(w); },
          [](const auto& a, const auto& b) {
              return same(a.header, b.header) && a.body.state == b.body.state && a.body.flags == b.body.flags &&
                     a.body.session == b.body.session && a.body.fault_bits == b.body.fault_bits &&
                     a.body.owner == b.body.owner && a.body.counters == b.body.counters;
          });
    const auto r = decode_descriptor_read_reply(m);
    if (r.ok()) check(r.value.body.chunk.size() <= kMaxDescriptorChunk && r.value.body.chunk.data() >= m.data() &&
                      r.value.body.chunk.data() + r.value.body.chunk.size() <= m.data() + m.size());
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


void authenticated(std::span<const std::uint8_t> in) {
    AuthKey key;
    key.id = 2;
    key.bytes.fill(0xA5);
    const std::array<std::uint8_t, 6> sender{0x02, 0x76, 0x64, 0x63, 0x00, 0xfe};
    const auto m = decode_message(in);
    if (!m.ok()) return;
    const AuthCheck c = check_auth_tag(m.value, in, key, sender);
    check(c != AuthCheck::ok || m.value.tag.size() == kAuthTagBytes || carries_nonce(m.value));
    (void)key_role(m.value.header);  // from the header alone, for any header
    const Nonce n = nonce_of(m.value);
    check(carries_nonce(m.value) || n == Nonce{});
    if (m.value.header.tag_length != 0 || m.value.length + kNonceBytes + kAuthTagBytes > 2048) return;
    std::array<std::uint8_t, 2048> buf{};
    std::memcpy(buf.data(), in.data(), m.value.length);
    // With a nonce trailer (the input's last byte decides) or without: a session key or the bus key.
    Nonce nonce{};
    nonce.fill(in.empty() ? 0 : in[0]);
    const bool with_nonce = !in.empty() && (in[in.size() - 1] & 0x80) != 0;
    if (with_nonce) key = derive_module_key(key, m.value.header.session, nonce, nonce);
    const Encoded t = add_auth_tag(buf, m.value.length, key, sender, with_nonce ? &nonce : nullptr);
    check(t.ok());
    const auto tagged = decode_message(std::span(buf).first(t.length));
    check(tagged.ok() && check_auth_tag(tagged.value, std::span(buf).first(t.length), key, sender) == AuthCheck::ok);
    check(carries_nonce(tagged.value) == with_nonce && (!with_nonce || nonce_of(tagged.value) == nonce));
    // Alter one byte before the CRC (chosen by the input), then make the CRC right again.
    const std::size_t at = in.empty() ? 0 : in[in.size() - 1] % (t.length - 4);
    buf[at] ^= static_cast<std::uint8_t>(1u << (in.size() % 8));
    const std::uint32_t crc = crc32c(std::span(buf).first(t.length - 4));
    for (int i = 0; i < 4; ++i) buf[t.length - 4 + static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(crc >> (24 - 8 * i));
    const auto altered = decode_message(std::span(buf).first(t.length));
    if (altered.ok()) check(check_auth_tag(altered.value, std::span(buf).first(t.length), key, sender) != AuthCheck::ok);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    if (size < 1) return 0;
    const std::span<const std::uint8_t> rest(data + 1, size - 1);
    switch (data[0] % 7) {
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
            agree(decode_message(rest), [&] { return can_id_for_message(rest); },
                  [](const MessageView& w) { return can_id_for_message(w); },
                  [](std::uint32_t a, std::uint32_t b) { return a == b; });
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
        case 6: authenticated(rest); break;
    }
    return 0;
}
