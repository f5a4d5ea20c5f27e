#include "can_link.hpp"

#include <algorithm>
#include <cstdio>
#include <cstring>

namespace vdc::dump {
namespace {

constexpr std::size_t kSocketcanHeader = 8;  // can_id (4), len, flags, 2 reserved
constexpr std::size_t kSllHeader = 16;
constexpr std::size_t kSll2Header = 20;
constexpr std::uint16_t kSllProtoCan = 0x000C;
constexpr std::uint16_t kSllProtoCanFd = 0x000D;
constexpr std::uint16_t kSllProtoCanXl = 0x000E;
constexpr std::uint8_t kCanXlFlag = 0x80;  // CANXL_XLF, where classic/FD frames have len

std::uint32_t be32(const std::uint8_t* p) {
    return static_cast<std::uint32_t>(p[0]) << 24 | static_cast<std::uint32_t>(p[1]) << 16 |
           static_cast<std::uint32_t>(p[2]) << 8 | p[3];
}

// `kind`: what the link layer said (SLL protocol), or unknown (DLT_CAN_SOCKETCAN: from the header).
enum class Kind { classic, fd, xl, unknown };

bool parse_socketcan(std::span<const std::uint8_t> b, bool big_endian_id, Kind kind, std::int64_t ts, CanRecord& out,
                     std::string& why) {
    if (b.size() < kSocketcanHeader) {
        why = "record shorter than the 8-byte SocketCAN header";
        return false;
    }
    out = CanRecord{};
    out.timestamp_ns = ts;
    if (big_endian_id) {
        out.can_id = be32(b.data());
    } else {
        std::memcpy(&out.can_id, b.data(), 4);  // host order
    }
    const std::uint8_t len = b[4], flags = b[5];
    if (kind == Kind::unknown) {
        // LINKTYPE_CAN_SOCKETCAN: CANFD_FDF is trusted when only known flag bits are set and the
        // reserved bytes are 0 (older writers left junk there); else the 72-byte record size
        // of a canfd_frame says FD.
        if (len & kCanXlFlag) kind = Kind::xl;
        else if ((flags & kCanFdFdf) && (flags & ~(kCanFdFdf | kCanFdBrs | kCanFdEsi)) == 0 && b[6] == 0 && b[7] == 0)
            kind = Kind::fd;
        else if (b.size() == kSocketcanHeader + proto::kCanFdData || len > proto::kCanClassicData) kind = Kind::fd;
        else kind = Kind::classic;
    }
    if (kind == Kind::xl) {
        out.xl = true;
        return true;  // not parsed further: never vdcbus traffic
    }
    out.fd = kind == Kind::fd;
    out.fd_flags = out.fd ? static_cast<std::uint8_t>(flags & (kCanFdBrs | kCanFdEsi)) : 0;
    const std::size_t max = out.fd ? proto::kCanFdData : proto::kCanClassicData;
    if (len > max) {
        why = "CAN frame length " + std::to_string(len) + " beyond " + std::to_string(max);
        return false;
    }
    if (b.size() < kSocketcanHeader + len) {
        why = "record cut inside the CAN data (" + std::to_string(b.size() - kSocketcanHeader) + " of " +
              std::to_string(len) + " bytes)";
        return false;
    }
    out.len = len;
    std::copy_n(b.begin() + kSocketcanHeader, len, out.data.begin());
    return true;
}

}  // namespace

bool parse_can_record(CanLinkType link, std::span<const std::uint8_t> bytes, std::int64_t timestamp_ns, CanRecord& out,
                      std::string& why) {
    if (link == CanLinkType::socketcan) return parse_socketcan(bytes, true, Kind::unknown, timestamp_ns, out, why);
    const std::size_t header = link == CanLinkType::sll ? kSllHeader : kSll2Header;
    if (bytes.size() < header) {
        why = "record shorter than the cooked (SLL) header";
        return false;
    }
    const std::size_t at = link == CanLinkType::sll ? 14 : 0;
    const std::uint16_t proto = static_cast<std::uint16_t>(bytes[at] << 8 | bytes[at + 1]);
    Kind kind;
    switch (proto) {
        case kSllProtoCan: kind = Kind::classic; break;
        case kSllProtoCanFd: kind = Kind::fd; break;
        case kSllProtoCanXl: kind = Kind::xl; break;
        default: {
            char b[64];
            std::snprintf(b, sizeof b, "cooked-header protocol 0x%04x, not CAN", proto);
            why = b;
            return false;
        }
    }
    return parse_socketcan(bytes.subspan(header), false, kind, timestamp_ns, out, why);
}

std::vector<std::uint8_t> socketcan_record(const CanRecord& r) {
    std::vector<std::uint8_t> b(kSocketcanHeader + (r.fd ? proto::kCanFdData : proto::kCanClassicData), 0);
    for (int i = 0; i < 4; ++i) b[static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(r.can_id >> (24 - 8 * i));
    b[4] = r.len;
    b[5] = r.fd ? static_cast<std::uint8_t>(kCanFdFdf | r.fd_flags) : 0;
    std::copy_n(r.data.begin(), std::min<std::size_t>(r.len, b.size() - kSocketcanHeader), b.begin() + kSocketcanHeader);
    return b;
}

bool is_vdc_identifier(const CanRecord& r) {
    if (r.xl || (r.can_id & (kCanEffFlag | kCanRtrFlag | kCanErrFlag))) return false;
    return proto::can_id_function(r.can_id & proto::kCanSffMask) <= static_cast<std::uint8_t>(proto::CanFunction::mgmt_reply);
}

DecodedFrame CanMessageStream::event(const CanRecord& r, CanEvent e) const {
    DecodedFrame f;
    f.timestamp_ns = r.timestamp_ns;
    f.link = Link::can;
    f.captured = f.wire_length = r.len;
    f.can.event = e;
    f.can.raw_id = r.can_id;
    f.can.id = r.can_id & ((r.can_id & kCanEffFlag) ? kCanEffMask : proto::kCanSffMask);
    f.can.fd = r.fd;
    f.can.fd_flags = r.fd_flags;
    f.can.segments = 1;
    f.can.first_segment_ns = r.timestamp_ns;
    return f;
}

DecodedFrame CanMessageStream::lost_message(const CanRecord& r, IdState& st) const {
    DecodedFrame e = event(r, CanEvent::segment_error);
    e.can.segment_error = SegmentError::lost_last_segment;
    e.can.segments = st.segments;
    e.can.first_segment_ns = st.first_ns;
    e.can.message_lost = true;
    st.in_progress = false;
    return e;
}

void CanMessageStream::push(const CanRecord& r, std::vector<DecodedFrame>& out) {
    if (!is_vdc_identifier(r)) {
        out.push_back(event(r, CanEvent::not_vdc));
        return;
    }
    const std::uint32_t id = r.can_id & proto::kCanSffMask;
    IdState& st = ids_[id];
    if (r.len == 0) {  // no segment header: the reassembler refuses it and keeps the slot as it was
        DecodedFrame e = event(r, CanEvent::segment_error);
        e.can.segment_error = SegmentError::empty_frame;
        out.push_back(std::move(e));
        return;
    }
    const std::uint8_t index = r.data[0] & 0x7Fu;
    const bool last = (r.data[0] & proto::kSegLast) != 0;
    // The reassembler restarts this identifier's slot and counts the unfinished message lost.
    if (index == 0 && st.in_progress) out.push_back(lost_message(r, st));
    if (index == 0) st.skipping = false;

    proto::CanFrame f;
    f.id = id;
    f.flags = r.fd ? static_cast<std::uint8_t>(proto::kCanFlagFd | ((r.fd_flags & kCanFdBrs) ? proto::kCanFlagBrs : 0)) : 0;
    f.len = r.len;
    std::copy_n(r.data.begin(), r.len, f.data.begin());
    proto::CanReassembler::Result res = reasm_.push(f);
    if (res.status == proto::CanReassembler::Status::error && res.error == proto::Error::no_slot) {
        // Every slot holds a message whose last segment never came (a receiver's cycle
        // watchdog would have dropped them): drop them all, report each lost, and go on.
        for (auto& [other, os] : ids_) {
            if (!os.in_progress) continue;
            CanRecord o = r;
            o.can_id = other;
            out.push_back(lost_message(o, os));
        }
        reasm_.abandon_all();
        res = reasm_.push(f);
    }
    const std::size_t segments = (st.in_progress ? st.segments : 0) + 1;
    const std::int64_t first_ns = st.in_progress ? st.first_ns : r.timestamp_ns;

    if (res.status == proto::CanReassembler::Status::error) {
        DecodedFrame e = event(r, CanEvent::segment_error);
        switch (res.error) {
            case proto::Error::segment_out_of_order: e.can.segment_error = SegmentError::out_of_order; break;
            case proto::Error::segment_without_start: e.can.segment_error = SegmentError::without_start; break;
            case proto::Error::no_slot: e.can.segment_error = SegmentError::no_slot; break;
            default: e.can.segment_error = SegmentError::too_long; break;
        }
        e.can.segment_index = index;
        e.can.segments = segments;
        e.can.first_segment_ns = first_ns;
        // The frames still coming for a message already dropped are errors too, not more lost messages.
        e.can.message_lost = !st.skipping;
        st.in_progress = false;
        st.skipping = !last;
        out.push_back(std::move(e));
        return;
    }
    if (res.status == proto::CanReassembler::Status::complete) {
        DecodedFrame m = event(r, CanEvent::message);
        m.captured = m.wire_length = res.message.size();
        m.can.segments = segments;
        m.can.first_segment_ns = first_ns;
        st.in_progress = false;
        decode_vdc_message(m, res.message, scales_);
        if (m.crc_ok) {
            m.can.identity_checked = true;
            const proto::Decoded<std::uint32_t> want = proto::can_id_for_message(res.message);
            m.can.identity_error = want.error;
            m.can.expected_id = want.value;
            m.can.identity_ok = want.ok() && want.value == id;
        }
        out.push_back(std::move(m));
        return;
    }
    if (index == 0) {
        st.in_progress = true;
        st.first_ns = r.timestamp_ns;
        st.segments = 1;
    } else {
        ++st.segments;
    }
}

void CanMessageStream::finish(std::int64_t timestamp_ns, std::vector<DecodedFrame>& out) {
    for (auto& [id, st] : ids_) {
        if (!st.in_progress) continue;
        CanRecord r;
        r.timestamp_ns = timestamp_ns;
        r.can_id = id;
        DecodedFrame e = event(r, CanEvent::segment_error);
        e.can.segment_error = SegmentError::unfinished_at_end;
        e.can.segments = st.segments;
        e.can.first_segment_ns = st.first_ns;
        st.in_progress = false;
        out.push_back(std::move(e));
    }
    reasm_.abandon_all();
}

}  // namespace vdc::dump
