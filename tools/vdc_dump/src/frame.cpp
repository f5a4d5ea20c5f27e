#include "frame.hpp"

#include "type_names.hpp"

#include <array>

namespace vdc::dump {
namespace {

using proto::Error;
using proto::MsgType;

// Every B/D frame carries at most 254 packages (first + count - 1 ≤ 254).
constexpr std::size_t kMaxPackages = 254;

template <class R>
void take_management(DecodedFrame& f, const proto::Decoded<proto::Management<R>>& d, std::optional<R>& slot) {
    f.error = d.error;
    if (d.ok()) slot = d.value.body;
}

// A module's A or C reply: one Package.
template <class R, class V>
void take_reply(DecodedFrame& f, const proto::Decoded<R>& d, V Package::*field) {
    f.error = d.error;
    if (!d.ok()) return;
    Package p;
    p.address = d.value.address;
    p.status = d.value.status;
    p.*field = d.value.value;
    f.packages.push_back(p);
}

// A broadcast B or D frame: one Package per module package it carries.
template <class P, class V>
void take_broadcast(DecodedFrame& f, const proto::Decoded<std::size_t>& d, const std::array<P, kMaxPackages>& buf,
                    V Package::*field) {
    f.error = d.error;
    if (!d.ok()) return;
    for (std::size_t j = 0; j < d.value && j < buf.size(); ++j) {
        Package p;
        p.address = buf[j].address;
        p.status = buf[j].status;
        p.*field = buf[j].value;
        f.packages.push_back(p);
    }
    f.first = f.packages.empty() ? 0 : f.packages.front().address;
    f.count = static_cast<std::uint8_t>(f.packages.size());
}

// `msg` is decode_message's checked view: the typed decoders do not compute the CRC again.
void decode_cyclic(DecodedFrame& f, const proto::MessageView& msg, const proto::ProtocolConfig& cfg) {
    f.cyclic = true;
    switch (f.header.type) {
        case MsgType::a_request: {
            f.exchange = proto::Exchange::A;
            const auto d = proto::decode_a_request(msg, cfg);
            f.error = d.error;
            if (d.error == Error::ok || d.error == Error::bad_module_count) {
                f.first = d.value.first;
                f.count = d.value.count;
            }
            break;
        }
        case MsgType::a_reply:
            f.exchange = proto::Exchange::A;
            take_reply(f, proto::decode_a_reply(msg, cfg), &Package::a);
            break;
        case MsgType::c_reply:
            f.exchange = proto::Exchange::C;
            take_reply(f, proto::decode_c_reply(msg, cfg), &Package::c);
            break;
        case MsgType::b: {
            f.exchange = proto::Exchange::B;
            static thread_local std::array<proto::BPackage, kMaxPackages> buf;
            take_broadcast(f, proto::decode_b_all(msg, cfg, buf), buf, &Package::b);
            break;
        }
        case MsgType::d: {
            f.exchange = proto::Exchange::D;
            static thread_local std::array<proto::DPackage, kMaxPackages> buf;
            take_broadcast(f, proto::decode_d_all(msg, cfg, buf), buf, &Package::d);
            break;
        }
        default: break;
    }
}

void decode_management(DecodedFrame& f, const proto::MessageView& msg) {
    switch (f.header.type) {
        case MsgType::discovery_request: f.error = proto::decode_discovery_request(msg).error; break;
        case MsgType::discovery_reply: take_management(f, proto::decode_discovery_reply(msg), f.discovery_reply); break;
        case MsgType::descriptor_read_request:
            take_management(f, proto::decode_descriptor_read_request(msg), f.descriptor_read_request);
            break;
        case MsgType::descriptor_read_reply: {
            const auto d = proto::decode_descriptor_read_reply(msg);
            f.error = d.error;
            if (d.ok()) {
                f.descriptor_read_reply = d.value.body;
                f.chunk_text.assign(d.value.body.chunk.begin(), d.value.body.chunk.end());
                f.descriptor_read_reply->chunk = {};  // the text lives in chunk_text
            }
            break;
        }
        case MsgType::configure: take_management(f, proto::decode_configure(msg), f.configure); break;
        case MsgType::state_command: take_management(f, proto::decode_state_command(msg), f.state_command); break;
        case MsgType::status_report: take_management(f, proto::decode_status_report(msg), f.status_report); break;
        case MsgType::diagnostics_request: f.error = proto::decode_diagnostics_request(msg).error; break;
        case MsgType::diagnostics_reply:
            take_management(f, proto::decode_diagnostics_reply(msg), f.diagnostics_reply);
            break;
        default: break;
    }
}

}  // namespace

bool from_master(MsgType t) {
    const auto e = find_type(t);
    return e && e->from_master;
}

const char* tag_verdict_name(TagVerdict v) {
    switch (v) {
        case TagVerdict::none: return "none";
        case TagVerdict::unchecked: return "unchecked";
        case TagVerdict::ok: return "ok";
        case TagVerdict::bad: return "bad";
        case TagVerdict::no_key: return "no_key";
        case TagVerdict::untagged: return "untagged";
    }
    return "unknown";
}

const char* segment_error_name(SegmentError e) {
    switch (e) {
        case SegmentError::none: return "none";
        case SegmentError::out_of_order: return "segment_out_of_order";
        case SegmentError::without_start: return "segment_without_start";
        case SegmentError::lost_last_segment: return "lost_last_segment";
        case SegmentError::too_long: return "too_long";
        case SegmentError::no_slot: return "no_slot";
        case SegmentError::empty_frame: return "empty_frame";
        case SegmentError::unfinished_at_end: return "unfinished_at_end";
    }
    return "unknown";
}

void decode_vdc_message(DecodedFrame& f, std::span<const std::uint8_t> msg, const proto::WireScales& scales) {
    f.is_vdc = true;
    const auto m = proto::decode_message(msg);
    f.error = m.error;
    f.header = m.value.header;
    // decode_message reads all 16 header bytes before checking them; the type is only set
    // once version and type have passed.
    f.header_read = msg.size() >= proto::kHeaderBytes;
    f.type_known = f.header_read && m.error != Error::bad_version && m.error != Error::unknown_type;
    // The decoder checks in this order (docs/protocol.md §7): header length, version, type,
    // profile, tag, total length, CRC, payload. Only errors past the CRC mean it was checked.
    f.crc_checked = m.ok() || m.error == Error::bad_crc;
    f.crc_ok = m.ok();
    if (!m.ok()) return;
    f.message.assign(msg.begin(), msg.begin() + static_cast<std::ptrdiff_t>(m.value.length));

    proto::ProtocolConfig cfg;
    cfg.profile = f.header.profile;  // decode whatever profile the sender used
    cfg.scales = scales;
    switch (f.header.type) {
        case MsgType::a_request:
        case MsgType::a_reply:
        case MsgType::b:
        case MsgType::c_reply:
        case MsgType::d: decode_cyclic(f, m.value, cfg); break;
        default: decode_management(f, m.value); break;
    }
}

DecodedFrame decode_frame(std::span<const std::uint8_t> bytes, std::size_t wire_length, std::int64_t timestamp_ns,
                          std::uint16_t ethertype, const proto::WireScales& scales) {
    DecodedFrame f;
    f.timestamp_ns = timestamp_ns;
    f.captured = bytes.size();
    f.wire_length = wire_length;
    f.link = Link::ethernet;
    const auto eth = proto::parse_eth_header(bytes, ethertype);
    if (eth.error == Error::short_buffer) {
        f.error = eth.error;
        return f;
    }
    f.ethernet_ok = true;
    f.eth = eth.value;
    if (!eth.ok()) {
        f.error = eth.error;
        return f;
    }
    decode_vdc_message(f, proto::eth_payload(bytes), scales);
    return f;
}

const char* type_name(MsgType t) {
    const auto e = find_type(t);
    return e ? e->name : "UNKNOWN";
}

const char* state_name(unsigned state, bool master_frame) {
    if (master_frame) {
        switch (state) {
            case 1: return "idle";
            case 2: return "running";
            default: return "unknown";
        }
    }
    switch (state) {
        case 0: return "unconfigured";
        case 1: return "configured";
        case 2: return "enabled";
        case 3: return "stopped";
        case 4: return "fault";
        default: return "unknown";
    }
}

}  // namespace vdc::dump
