#include "vdcbus/protocol/message.hpp"

#include <cstring>

#include "vdcbus/protocol/byte_io.hpp"
#include "vdcbus/protocol/crc32c.hpp"

namespace vdc::proto {

bool is_known_type(std::uint8_t t) {
    return (t >= 0x01 && t <= 0x05) || (t >= 0x10 && t <= 0x18);
}

Decoded<MessageView> decode_message(std::span<const std::uint8_t> bytes) {
    Decoded<MessageView> r;
    if (bytes.size() < kHeaderBytes) { r.error = Error::short_buffer; return r; }
    detail::Reader rd{bytes};
    Header& h = r.value.header;
    h.version = rd.u8();
    const std::uint8_t type = rd.u8();
    h.flags = rd.u8();
    h.address = rd.u8();
    h.cycle = rd.u32();
    h.session = rd.u16();
    h.status = rd.u16();
    h.payload_length = rd.u16();
    const std::uint8_t profile = rd.u8();
    h.tag_length = rd.u8();
    if (h.version != kVersion) { r.error = Error::bad_version; return r; }
    if (!is_known_type(type)) { r.error = Error::unknown_type; return r; }
    h.type = static_cast<MsgType>(type);
    if (profile > 1) { r.error = Error::bad_profile; return r; }
    h.profile = static_cast<Profile>(profile);
    const bool tag_flag = (h.flags & kFlagAuthTag) != 0;
    if (tag_flag != (h.tag_length != 0)) { r.error = Error::bad_tag; return r; }
    const std::size_t len = message_length(h.payload_length, h.tag_length);
    if (bytes.size() < len) { r.error = Error::short_buffer; return r; }
    const std::size_t body = len - kCrcBytes;
    const std::uint32_t crc = crc32c(bytes.first(body));
    detail::Reader crc_rd{bytes.subspan(body, kCrcBytes)};
    if (crc_rd.u32() != crc) { r.error = Error::bad_crc; return r; }
    r.value.payload = bytes.subspan(kHeaderBytes, h.payload_length);
    r.value.tag = bytes.subspan(kHeaderBytes + h.payload_length, h.tag_length);
    r.value.length = len;
    return r;
}

namespace detail {

Error begin_message(std::span<std::uint8_t> out, MsgType type, std::uint8_t address, Profile profile,
                    const MessageContext& ctx, std::size_t payload_bytes) {
    if (ctx.auth_tag.size() > 255) return Error::bad_tag;
    if (payload_bytes > 0xFFFF || out.size() < message_length(payload_bytes, ctx.auth_tag.size()))
        return Error::buffer_too_small;
    Writer w{out};
    w.u8(kVersion);
    w.u8(static_cast<std::uint8_t>(type));
    w.u8(ctx.auth_tag.empty() ? 0 : kFlagAuthTag);
    w.u8(address);
    w.u32(ctx.cycle);
    w.u16(ctx.session);
    w.u16(ctx.status);
    w.u16(static_cast<std::uint16_t>(payload_bytes));
    w.u8(static_cast<std::uint8_t>(profile));
    w.u8(static_cast<std::uint8_t>(ctx.auth_tag.size()));
    return Error::ok;
}

std::size_t seal_message(std::span<std::uint8_t> out, std::size_t payload_bytes, const MessageContext& ctx,
                         std::uint16_t extra_status) {
    const std::uint16_t status = static_cast<std::uint16_t>(ctx.status | extra_status);
    out[10] = static_cast<std::uint8_t>(status >> 8);
    out[11] = static_cast<std::uint8_t>(status);
    Writer w{out, kHeaderBytes + payload_bytes};
    w.bytes(ctx.auth_tag);
    const std::uint32_t crc = crc32c(out.first(w.pos));
    w.u32(crc);
    return w.pos;
}

}  // namespace detail
}  // namespace vdc::proto
