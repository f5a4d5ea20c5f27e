#include "vdcbus/protocol/cyclic.hpp"

#include "vdcbus/protocol/byte_io.hpp"
#include "vdcbus/protocol/ethernet.hpp"
#include "vdcbus/protocol/quantize.hpp"

namespace vdc::proto {
namespace {

using detail::Reader;
using detail::Writer;

// Field writers/readers for one profile. Scales per docs/protocol.md §4.2.
struct FieldCodec {
    const ProtocolConfig& cfg;
    bool c16() const { return cfg.profile == Profile::compact16; }

    void put(Writer& w, double v, double scale, std::uint32_t& sat) const {
        if (c16()) w.i16(static_cast<std::int16_t>(quantize(v, scale, kMaxCode16, sat)));
        else w.f32(to_wire_f32(v, sat));
    }
    double get(Reader& r, double scale) const {
        return c16() ? dequantize(r.i16(), scale, kMaxCode16) : static_cast<double>(r.f32());
    }
    // V = [v; ω]: linear scale for 0..2, angular for 3..5.
    void put_twist(Writer& w, const Vec6& x, std::uint32_t& sat) const {
        for (int i = 0; i < 6; ++i) put(w, x[i], i < 3 ? cfg.scales.linear_velocity : cfg.scales.angular_velocity, sat);
    }
    Vec6 get_twist(Reader& r) const {
        Vec6 x;
        for (int i = 0; i < 6; ++i) x[i] = get(r, i < 3 ? cfg.scales.linear_velocity : cfg.scales.angular_velocity);
        return x;
    }
};

// Writes the package header, then body(w, sat), then patches the SATURATED bit.
template <class Body>
std::uint32_t put_package(Writer& w, std::uint8_t address, std::uint8_t status, Body&& body) {
    const std::size_t status_pos = w.pos + 1;
    w.u8(address);
    w.u8(static_cast<std::uint8_t>(status & ~kPkgSaturated));
    std::uint32_t sat = 0;
    body(w, sat);
    if (sat != 0 && !w.overflow) w.buf[status_pos] |= kPkgSaturated;
    return sat;
}

void put_a(const FieldCodec& fc, Writer& w, const CommA& a, std::uint32_t& sat) {
    if (fc.c16()) {
        w.i24(quantize(a.joint_position, fc.cfg.scales.position, kMaxCode24, sat));
    } else {
        w.f32(to_wire_f32(a.joint_position, sat));
        w.f32(to_wire_f32(a.joint_velocity, sat));
    }
}
CommA get_a(const FieldCodec& fc, Reader& r) {
    CommA a;
    if (fc.c16()) {
        a.joint_position = dequantize(r.i24(), fc.cfg.scales.position, kMaxCode24);
    } else {
        a.joint_position = r.f32();
        a.joint_velocity = r.f32();
        a.has_joint_velocity = true;
    }
    return a;
}

void put_b(const FieldCodec& fc, Writer& w, const CommB& b, std::uint32_t& sat) {
    fc.put_twist(w, b.velocity, sat);
    fc.put_twist(w, b.required_velocity, sat);
    fc.put(w, b.required_joint_velocity, fc.cfg.scales.joint_velocity, sat);
    for (int i = 0; i < 3; ++i) fc.put(w, b.gravity_up[i], fc.cfg.scales.gravity, sat);
    if (!fc.c16()) {
        for (int i = 0; i < 6; ++i) w.f32(to_wire_f32(b.required_acceleration[i], sat));
        w.f32(to_wire_f32(b.required_joint_acceleration, sat));
    }
}
CommB get_b(const FieldCodec& fc, Reader& r) {
    CommB b;
    b.velocity = fc.get_twist(r);
    b.required_velocity = fc.get_twist(r);
    b.required_joint_velocity = fc.get(r, fc.cfg.scales.joint_velocity);
    for (int i = 0; i < 3; ++i) b.gravity_up[i] = fc.get(r, fc.cfg.scales.gravity);
    if (!fc.c16()) {
        for (int i = 0; i < 6; ++i) b.required_acceleration[i] = r.f32();
        b.required_joint_acceleration = r.f32();
        b.has_required_acceleration = true;
    }
    return b;
}

void put_c(const FieldCodec& fc, Writer& w, const CommC& c, std::uint32_t& sat) {
    for (int i = 0; i < 6; ++i) fc.put(w, c.required_net_force[i], i < 3 ? fc.cfg.scales.force : fc.cfg.scales.moment, sat);
}
CommC get_c(const FieldCodec& fc, Reader& r) {
    CommC c;
    for (int i = 0; i < 6; ++i) c.required_net_force[i] = fc.get(r, i < 3 ? fc.cfg.scales.force : fc.cfg.scales.moment);
    return c;
}

void put_d(const FieldCodec& fc, Writer& w, const CommD& d, std::uint32_t& sat) {
    fc.put(w, d.projection_torque, fc.cfg.scales.torque, sat);
}
CommD get_d(const FieldCodec& fc, Reader& r) {
    CommD d;
    d.projection_torque = fc.get(r, fc.cfg.scales.torque);
    return d;
}
// The baselines' joint torque: the same one value at the same scale, so the same bytes as D_k.
void put_joint_torque(const FieldCodec& fc, Writer& w, const JointTorqueCommand& t, std::uint32_t& sat) {
    fc.put(w, t.joint_torque, fc.cfg.scales.torque, sat);
}
JointTorqueCommand get_joint_torque(const FieldCodec& fc, Reader& r) {
    return JointTorqueCommand{fc.get(r, fc.cfg.scales.torque)};
}

bool range_valid(std::size_t first, std::size_t count) {
    return first >= 1 && count >= 1 && first + count - 1 <= kMaxModuleAddress;
}

// Check a message decode_message accepted is `type` in the configured profile. No CRC here:
// the view is already checked, so a receiver computes the CRC once per frame.
Error open(const MessageView& m, const ProtocolConfig& cfg, MsgType type) {
    if (m.header.type != type) return Error::wrong_type;
    if (m.header.profile != cfg.profile) return Error::bad_profile;
    if (!scales_valid(cfg.scales)) return Error::bad_config;
    return Error::ok;
}

// The byte-span decoders: decode_message, then the view decoder.
template <class R, class F>
Decoded<R> from_bytes(std::span<const std::uint8_t> msg, F&& decode_view) {
    const Decoded<MessageView> m = decode_message(msg);
    if (!m.ok()) {
        Decoded<R> r;
        r.error = m.error;
        return r;
    }
    return decode_view(m.value);
}

// Multi-module message (B, D): packages for first … first+count-1.
template <class T, class Put>
Encoded encode_multi(std::span<std::uint8_t> out, const ProtocolConfig& cfg, const MessageContext& ctx, MsgType type,
                     Exchange x, std::uint8_t first, std::span<const T> values, Put put) {
    if (const Error e = validate(cfg); e != Error::ok) return {0, 0, e};
    // The protocol-wide cap is the raw-Ethernet MTU, the largest message any vdcbus transport
    // carries; a caller on a smaller transport splits with its own max_payload() first.
    if (!range_valid(first, values.size()) ||
        values.size() > max_packages_per_message(x, cfg.profile, ctx.auth_tag.size(), kEthMaxPayload))
        return {0, 0, Error::bad_module_count};
    const std::size_t pb = package_bytes(x, cfg.profile);
    const std::size_t payload = kRangeBytes + values.size() * pb;
    if (const Error e = detail::begin_message(out, type, kBroadcast, cfg.profile, ctx, payload); e != Error::ok)
        return {0, 0, e};
    Writer w{out, kHeaderBytes};
    w.u8(first);
    w.u8(static_cast<std::uint8_t>(values.size()));
    const FieldCodec fc{cfg};
    std::uint32_t sat = 0;
    for (std::size_t j = 0; j < values.size(); ++j)
        sat += put_package(w, static_cast<std::uint8_t>(first + j), 0,
                           [&](Writer& ww, std::uint32_t& s) { put(fc, ww, values[j], s); });
    const std::size_t len = detail::seal_message(out, payload, ctx, sat ? kStatusSaturated : 0);
    return {len, sat, Error::ok};
}

// Validate a multi-module message and return (first, count) with the payload reader after them.
struct Multi {
    MessageView view;
    std::uint8_t first = 0;
    std::uint8_t count = 0;
};
Decoded<Multi> open_multi(const MessageView& msg, const ProtocolConfig& cfg, MsgType type, Exchange x) {
    Decoded<Multi> r;
    if (const Error e = open(msg, cfg, type); e != Error::ok) { r.error = e; return r; }
    r.value.view = msg;
    const auto& p = msg.payload;
    if (p.size() < kRangeBytes) { r.error = Error::bad_length; return r; }
    r.value.first = p[0];
    r.value.count = p[1];
    if (!range_valid(r.value.first, r.value.count)) { r.error = Error::bad_module_count; return r; }
    if (p.size() != kRangeBytes + std::size_t(r.value.count) * package_bytes(x, cfg.profile)) r.error = Error::bad_length;
    return r;
}

// Single-package reply (A, C).
template <class T, class Put>
Encoded encode_single(std::span<std::uint8_t> out, const ProtocolConfig& cfg, const MessageContext& ctx, MsgType type,
                      Exchange x, std::uint8_t address, std::uint8_t status, const T& value, Put put) {
    if (const Error e = validate(cfg); e != Error::ok) return {0, 0, e};
    if (address == kUnconfigured || address == kBroadcast) return {0, 0, Error::bad_address};
    const std::size_t payload = package_bytes(x, cfg.profile);
    if (const Error e = detail::begin_message(out, type, address, cfg.profile, ctx, payload); e != Error::ok)
        return {0, 0, e};
    Writer w{out, kHeaderBytes};
    const FieldCodec fc{cfg};
    const std::uint32_t sat =
        put_package(w, address, status, [&](Writer& ww, std::uint32_t& s) { put(fc, ww, value, s); });
    const std::size_t len = detail::seal_message(out, payload, ctx, sat ? kStatusSaturated : 0);
    return {len, sat, Error::ok};
}

template <class R, class Get>
Decoded<R> decode_single(const MessageView& m, const ProtocolConfig& cfg, MsgType type, Exchange x, Get get) {
    Decoded<R> r;
    if (const Error e = open(m, cfg, type); e != Error::ok) { r.error = e; return r; }
    r.value.header = m.header;
    if (m.payload.size() != package_bytes(x, cfg.profile)) { r.error = Error::bad_length; return r; }
    Reader rd{m.payload};
    r.value.address = rd.u8();
    r.value.status = rd.u8();
    if (r.value.address != m.header.address || r.value.address == kUnconfigured || r.value.address == kBroadcast) {
        r.error = Error::bad_address;
        return r;
    }
    r.value.value = get(FieldCodec{cfg}, rd);
    return r;
}

template <class R, class Get>
Decoded<R> decode_for(const MessageView& msg, const ProtocolConfig& cfg, MsgType type, Exchange x,
                      std::uint8_t address, Get get) {
    Decoded<R> r;
    const Decoded<Multi> m = open_multi(msg, cfg, type, x);
    if (!m.ok()) { r.error = m.error; return r; }
    r.value.header = m.value.view.header;
    if (address < m.value.first || address >= m.value.first + m.value.count) { r.error = Error::not_addressed; return r; }
    const std::size_t pb = package_bytes(x, cfg.profile);
    Reader rd{m.value.view.payload.subspan(kRangeBytes + (address - m.value.first) * pb, pb)};
    r.value.address = rd.u8();
    r.value.status = rd.u8();
    if (r.value.address != address) { r.error = Error::bad_address; return r; }
    r.value.value = get(FieldCodec{cfg}, rd);
    return r;
}

template <class R, class Get>
Decoded<std::size_t> decode_all(const MessageView& msg, const ProtocolConfig& cfg, MsgType type, Exchange x,
                                std::span<R> out, Get get) {
    Decoded<std::size_t> r;
    const Decoded<Multi> m = open_multi(msg, cfg, type, x);
    if (!m.ok()) { r.error = m.error; return r; }
    const std::size_t pb = package_bytes(x, cfg.profile);
    for (std::size_t j = 0; j < m.value.count; ++j) {
        Reader rd{m.value.view.payload.subspan(kRangeBytes + j * pb, pb)};
        R pkg;
        pkg.header = m.value.view.header;
        pkg.address = rd.u8();
        pkg.status = rd.u8();
        if (pkg.address != m.value.first + j) { r.error = Error::bad_address; return r; }
        pkg.value = get(FieldCodec{cfg}, rd);
        if (j < out.size()) out[j] = pkg;
    }
    r.value = m.value.count;
    return r;
}

}  // namespace

std::size_t max_packages_per_message(Exchange x, Profile p, std::size_t tag_bytes, std::size_t max_message_bytes) {
    const std::size_t fixed = message_length(kRangeBytes, tag_bytes);
    if (fixed >= max_message_bytes) return 0;
    const std::size_t n = (max_message_bytes - fixed) / package_bytes(x, p);
    return n > kMaxModuleAddress ? kMaxModuleAddress : n;
}

Encoded encode_a_request(std::span<std::uint8_t> out, const ProtocolConfig& cfg, const MessageContext& ctx,
                         std::uint8_t first, std::uint8_t count) {
    if (const Error e = validate(cfg); e != Error::ok) return {0, 0, e};
    if (!range_valid(first, count)) return {0, 0, Error::bad_module_count};
    if (const Error e = detail::begin_message(out, MsgType::a_request, kBroadcast, cfg.profile, ctx, kRangeBytes);
        e != Error::ok)
        return {0, 0, e};
    out[kHeaderBytes] = first;
    out[kHeaderBytes + 1] = count;
    return {detail::seal_message(out, kRangeBytes, ctx), 0, Error::ok};
}

Decoded<ARequest> decode_a_request(const MessageView& m, const ProtocolConfig& cfg) {
    Decoded<ARequest> r;
    if (const Error e = open(m, cfg, MsgType::a_request); e != Error::ok) { r.error = e; return r; }
    r.value.header = m.header;
    if (m.payload.size() != kRangeBytes) { r.error = Error::bad_length; return r; }
    r.value.first = m.payload[0];
    r.value.count = m.payload[1];
    if (!range_valid(r.value.first, r.value.count)) r.error = Error::bad_module_count;
    return r;
}
Decoded<ARequest> decode_a_request(std::span<const std::uint8_t> msg, const ProtocolConfig& cfg) {
    return from_bytes<ARequest>(msg, [&](const MessageView& m) { return decode_a_request(m, cfg); });
}

Encoded encode_a_reply(std::span<std::uint8_t> out, const ProtocolConfig& cfg, const MessageContext& ctx,
                       std::uint8_t address, std::uint8_t status, const CommA& value) {
    return encode_single(out, cfg, ctx, MsgType::a_reply, Exchange::A, address, status, value, put_a);
}
Decoded<AReply> decode_a_reply(const MessageView& msg, const ProtocolConfig& cfg) {
    return decode_single<AReply>(msg, cfg, MsgType::a_reply, Exchange::A, get_a);
}
Decoded<AReply> decode_a_reply(std::span<const std::uint8_t> msg, const ProtocolConfig& cfg) {
    return from_bytes<AReply>(msg, [&](const MessageView& m) { return decode_a_reply(m, cfg); });
}
Encoded encode_b(std::span<std::uint8_t> out, const ProtocolConfig& cfg, const MessageContext& ctx, std::uint8_t first,
                 std::span<const CommB> values) {
    return encode_multi(out, cfg, ctx, MsgType::b, Exchange::B, first, values, put_b);
}
Decoded<BPackage> decode_b_for(const MessageView& msg, const ProtocolConfig& cfg, std::uint8_t address) {
    return decode_for<BPackage>(msg, cfg, MsgType::b, Exchange::B, address, get_b);
}
Decoded<BPackage> decode_b_for(std::span<const std::uint8_t> msg, const ProtocolConfig& cfg, std::uint8_t address) {
    return from_bytes<BPackage>(msg, [&](const MessageView& m) { return decode_b_for(m, cfg, address); });
}
Decoded<std::size_t> decode_b_all(const MessageView& msg, const ProtocolConfig& cfg, std::span<BPackage> out) {
    return decode_all(msg, cfg, MsgType::b, Exchange::B, out, get_b);
}
Decoded<std::size_t> decode_b_all(std::span<const std::uint8_t> msg, const ProtocolConfig& cfg, std::span<BPackage> out) {
    return from_bytes<std::size_t>(msg, [&](const MessageView& m) { return decode_b_all(m, cfg, out); });
}
Encoded encode_c_reply(std::span<std::uint8_t> out, const ProtocolConfig& cfg, const MessageContext& ctx,
                       std::uint8_t address, std::uint8_t status, const CommC& value) {
    return encode_single(out, cfg, ctx, MsgType::c_reply, Exchange::C, address, status, value, put_c);
}
Decoded<CReply> decode_c_reply(const MessageView& msg, const ProtocolConfig& cfg) {
    return decode_single<CReply>(msg, cfg, MsgType::c_reply, Exchange::C, get_c);
}
Decoded<CReply> decode_c_reply(std::span<const std::uint8_t> msg, const ProtocolConfig& cfg) {
    return from_bytes<CReply>(msg, [&](const MessageView& m) { return decode_c_reply(m, cfg); });
}
Encoded encode_d(std::span<std::uint8_t> out, const ProtocolConfig& cfg, const MessageContext& ctx, std::uint8_t first,
                 std::span<const CommD> values) {
    return encode_multi(out, cfg, ctx, MsgType::d, Exchange::D, first, values, put_d);
}
Decoded<DPackage> decode_d_for(const MessageView& msg, const ProtocolConfig& cfg, std::uint8_t address) {
    return decode_for<DPackage>(msg, cfg, MsgType::d, Exchange::D, address, get_d);
}
Decoded<DPackage> decode_d_for(std::span<const std::uint8_t> msg, const ProtocolConfig& cfg, std::uint8_t address) {
    return from_bytes<DPackage>(msg, [&](const MessageView& m) { return decode_d_for(m, cfg, address); });
}
Decoded<std::size_t> decode_d_all(const MessageView& msg, const ProtocolConfig& cfg, std::span<DPackage> out) {
    return decode_all(msg, cfg, MsgType::d, Exchange::D, out, get_d);
}
Decoded<std::size_t> decode_d_all(std::span<const std::uint8_t> msg, const ProtocolConfig& cfg, std::span<DPackage> out) {
    return from_bytes<std::size_t>(msg, [&](const MessageView& m) { return decode_d_all(m, cfg, out); });
}

Encoded encode_d_joint_torque(std::span<std::uint8_t> out, const ProtocolConfig& cfg, const MessageContext& ctx,
                              std::uint8_t first, std::span<const JointTorqueCommand> values) {
    return encode_multi(out, cfg, ctx, MsgType::d, Exchange::D, first, values, put_joint_torque);
}
Decoded<DJointTorque> decode_d_joint_torque_for(const MessageView& msg, const ProtocolConfig& cfg,
                                                std::uint8_t address) {
    return decode_for<DJointTorque>(msg, cfg, MsgType::d, Exchange::D, address, get_joint_torque);
}
Decoded<DJointTorque> decode_d_joint_torque_for(std::span<const std::uint8_t> msg, const ProtocolConfig& cfg,
                                                std::uint8_t address) {
    return from_bytes<DJointTorque>(msg, [&](const MessageView& m) { return decode_d_joint_torque_for(m, cfg, address); });
}

}  // namespace vdc::proto
