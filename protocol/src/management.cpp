#include "vdcbus/protocol/management.hpp"

#include <cmath>
#include <cstring>

#include "vdcbus/protocol/byte_io.hpp"
#include "vdcbus/protocol/quantize.hpp"
#include "vdcbus/support/bit_names.hpp"

namespace vdc::proto {

std::string fault_text(std::uint32_t bits) {
    static constexpr const char* names[] = {"over_temperature", "over_current",   "encoder",    "supply",
                                            "cycle_watchdog",   "integrity",      "saturation", "configuration",
                                            "position_limit",   "velocity_limit", "joint_link", "non_finite"};
    return support::bit_names(bits, names);
}

const char* diagnostic_counter_name(std::size_t i) noexcept {
    static constexpr const char* names[diag::count] = {
        "frames",         "crc_errors",      "decode_errors", "wrong_session",  "stale_cycle",
        "foreign_source", "auth_refused",    "a_replies",     "torques_applied", "held_b",
        "d_too_old",      "watchdog_trips",  "limit_trips",   "hardware_faults"};
    return i < diag::count ? names[i] : "?";
}

const char* to_string(ModuleState s) noexcept {
    switch (s) {
        case ModuleState::unconfigured: return "unconfigured";
        case ModuleState::configured: return "configured";
        case ModuleState::enabled: return "enabled";
        case ModuleState::stopped: return "stopped";
        case ModuleState::fault: return "fault";
    }
    return "?";
}

const char* to_string(StateCommandCode c) noexcept {
    switch (c) {
        case StateCommandCode::enable: return "enable";
        case StateCommandCode::disable: return "disable";
        case StateCommandCode::stop: return "stop";
        case StateCommandCode::reset: return "reset";
    }
    return "unknown";
}

const char* to_string(ReportReason r) noexcept {
    switch (r) {
        case ReportReason::configure_reply: return "configure_reply";
        case ReportReason::state_command_reply: return "state_command_reply";
        case ReportReason::fault_raised: return "fault_raised";
        case ReportReason::fault_cleared: return "fault_cleared";
    }
    return "unknown";
}

const char* to_string(ReportResult r) noexcept {
    switch (r) {
        case ReportResult::accepted: return "accepted";
        case ReportResult::rejected_invalid: return "rejected_invalid";
        case ReportResult::rejected_state: return "rejected_state";
    }
    return "unknown";
}

namespace {

using detail::Reader;
using detail::Writer;

constexpr std::size_t kDiscoveryReplyBytes = 92;
constexpr std::size_t kDescriptorRequestBytes = 6;
constexpr std::size_t kDescriptorReplyFixed = 10;
constexpr std::size_t kConfigureBytes = 72;
constexpr std::size_t kStateCommandBytes = 1;
constexpr std::size_t kStatusReportBytes = 12;
constexpr std::size_t kDiagnosticsFixed = 20;
constexpr std::size_t kDiagnosticsReplyBytes = kDiagnosticsFixed + 4 * diag::count;

template <class Body>
Encoded encode_mgmt(std::span<std::uint8_t> out, const MessageContext& ctx, Profile profile, MsgType type,
                    std::uint8_t address, std::size_t payload, Body&& body) {
    if (profile != Profile::compact16 && profile != Profile::full32) return {0, 0, Error::bad_profile};
    if (const Error e = detail::begin_message(out, type, address, profile, ctx, payload); e != Error::ok) return {0, 0, e};
    Writer w{out.first(kHeaderBytes + payload), kHeaderBytes};
    body(w);
    if (w.overflow || w.pos != kHeaderBytes + payload) return {0, 0, Error::buffer_too_small};
    return {detail::seal_message(out, payload, ctx), 0, Error::ok};
}

// Open a management message of `type` with an exact payload length (or ≥ `payload` when
// `at_least`), then parse(reader, body) → Error.
// The view is already checked by decode_message: no CRC here.
template <class T, class Parse>
Decoded<Management<T>> decode_mgmt(const MessageView& m, MsgType type, std::size_t payload, bool at_least,
                                   Parse&& parse) {
    Decoded<Management<T>> r;
    r.value.header = m.header;
    if (m.header.type != type) { r.error = Error::wrong_type; return r; }
    const std::size_t n = m.payload.size();
    if (at_least ? n < payload : n != payload) { r.error = Error::bad_length; return r; }
    Reader rd{m.payload};
    r.error = parse(rd, r.value.body);
    return r;
}

// The byte-span decoders: decode_message, then the view decoder.
template <class T>
Decoded<Management<T>> from_bytes(std::span<const std::uint8_t> msg,
                                  Decoded<Management<T>> (*decode_view)(const MessageView&)) {
    const Decoded<MessageView> m = decode_message(msg);
    if (!m.ok()) {
        Decoded<Management<T>> r;
        r.error = m.error;
        return r;
    }
    return decode_view(m.value);
}

bool state_valid(std::uint8_t s) { return s <= static_cast<std::uint8_t>(ModuleState::fault); }

}  // namespace

Encoded encode_discovery_request(std::span<std::uint8_t> out, const MessageContext& ctx, Profile profile) {
    return encode_mgmt(out, ctx, profile, MsgType::discovery_request, kBroadcast, 0, [](Writer&) {});
}
Decoded<Management<Empty>> decode_discovery_request(const MessageView& msg) {
    return decode_mgmt<Empty>(msg, MsgType::discovery_request, 0, false, [](Reader&, Empty&) { return Error::ok; });
}
Decoded<Management<Empty>> decode_discovery_request(std::span<const std::uint8_t> msg) {
    return from_bytes<Empty>(msg, &decode_discovery_request);
}

Encoded encode_discovery_reply(std::span<std::uint8_t> out, const MessageContext& ctx, Profile profile,
                               std::uint8_t address, const DiscoveryReply& v) {
    if (!state_valid(static_cast<std::uint8_t>(v.state))) return {0, 0, Error::bad_field};
    return encode_mgmt(out, ctx, profile, MsgType::discovery_reply, address, kDiscoveryReplyBytes, [&](Writer& w) {
        w.bytes({reinterpret_cast<const std::uint8_t*>(v.name.data()), v.name.size()});
        w.bytes({reinterpret_cast<const std::uint8_t*>(v.serial.data()), v.serial.size()});
        w.u16(v.firmware_major);
        w.u16(v.firmware_minor);
        w.u16(v.firmware_patch);
        w.u32(v.descriptor_length);
        w.bytes(v.descriptor_hash);
        w.u8(v.profiles);
        w.u8(static_cast<std::uint8_t>(v.state));
    });
}
Decoded<Management<DiscoveryReply>> decode_discovery_reply(const MessageView& msg) {
    return decode_mgmt<DiscoveryReply>(msg, MsgType::discovery_reply, kDiscoveryReplyBytes, false,
                                       [](Reader& r, DiscoveryReply& v) {
        std::memcpy(v.name.data(), r.bytes(32).data(), 32);
        std::memcpy(v.serial.data(), r.bytes(16).data(), 16);
        v.firmware_major = r.u16();
        v.firmware_minor = r.u16();
        v.firmware_patch = r.u16();
        v.descriptor_length = r.u32();
        std::memcpy(v.descriptor_hash.data(), r.bytes(32).data(), 32);
        v.profiles = r.u8();
        const std::uint8_t s = r.u8();
        if (!state_valid(s)) return Error::bad_field;
        v.state = static_cast<ModuleState>(s);
        return Error::ok;
    });
}
Decoded<Management<DiscoveryReply>> decode_discovery_reply(std::span<const std::uint8_t> msg) {
    return from_bytes<DiscoveryReply>(msg, &decode_discovery_reply);
}

Encoded encode_descriptor_read_request(std::span<std::uint8_t> out, const MessageContext& ctx, Profile profile,
                                       std::uint8_t address, const DescriptorReadRequest& v) {
    if (v.length == 0 || v.length > kMaxDescriptorChunk) return {0, 0, Error::bad_field};
    return encode_mgmt(out, ctx, profile, MsgType::descriptor_read_request, address, kDescriptorRequestBytes,
                       [&](Writer& w) { w.u32(v.offset); w.u16(v.length); });
}
Decoded<Management<DescriptorReadRequest>> decode_descriptor_read_request(const MessageView& msg) {
    return decode_mgmt<DescriptorReadRequest>(msg, MsgType::descriptor_read_request, kDescriptorRequestBytes, false,
                                              [](Reader& r, DescriptorReadRequest& v) {
        v.offset = r.u32();
        v.length = r.u16();
        return (v.length == 0 || v.length > kMaxDescriptorChunk) ? Error::bad_field : Error::ok;
    });
}
Decoded<Management<DescriptorReadRequest>> decode_descriptor_read_request(std::span<const std::uint8_t> msg) {
    return from_bytes<DescriptorReadRequest>(msg, &decode_descriptor_read_request);
}

Encoded encode_descriptor_read_reply(std::span<std::uint8_t> out, const MessageContext& ctx, Profile profile,
                                     std::uint8_t address, const DescriptorReadReply& v) {
    if (v.chunk.size() > kMaxDescriptorChunk || std::uint64_t(v.offset) + v.chunk.size() > v.total_length)
        return {0, 0, Error::bad_field};
    return encode_mgmt(out, ctx, profile, MsgType::descriptor_read_reply, address,
                       kDescriptorReplyFixed + v.chunk.size(), [&](Writer& w) {
        w.u32(v.offset);
        w.u32(v.total_length);
        w.u16(static_cast<std::uint16_t>(v.chunk.size()));
        w.bytes(v.chunk);
    });
}
Decoded<Management<DescriptorReadReply>> decode_descriptor_read_reply(const MessageView& msg) {
    return decode_mgmt<DescriptorReadReply>(msg, MsgType::descriptor_read_reply, kDescriptorReplyFixed, true,
                                            [](Reader& r, DescriptorReadReply& v) {
        v.offset = r.u32();
        v.total_length = r.u32();
        const std::uint16_t n = r.u16();
        if (r.buf.size() != kDescriptorReplyFixed + n) return Error::bad_length;
        if (n > kMaxDescriptorChunk || std::uint64_t(v.offset) + n > v.total_length) return Error::bad_field;
        v.chunk = r.bytes(n);
        return Error::ok;
    });
}
Decoded<Management<DescriptorReadReply>> decode_descriptor_read_reply(std::span<const std::uint8_t> msg) {
    return from_bytes<DescriptorReadReply>(msg, &decode_descriptor_read_reply);
}

Encoded encode_configure(std::span<std::uint8_t> out, const MessageContext& ctx, Profile profile,
                         std::uint8_t address, const Configure& v) {
    if (v.address == kUnconfigured || v.address == kBroadcast || v.session == 0 || v.cycle_rate_hz == 0 ||
        v.cycle_rate_hz > kMaxCycleRateHz || static_cast<std::uint8_t>(v.profile) > 1 || !scales_valid(v.scales))
        return {0, 0, Error::bad_field};
    return encode_mgmt(out, ctx, profile, MsgType::configure, address, kConfigureBytes, [&](Writer& w) {
        w.u8(v.address);
        w.u8(static_cast<std::uint8_t>(v.profile));
        w.u16(v.session);
        w.u32(v.cycle_rate_hz);
        const WireScales& s = v.scales;
        for (const double x : {s.position, s.joint_velocity, s.linear_velocity, s.angular_velocity, s.gravity, s.force,
                               s.moment, s.torque})
            w.f64(x);
    });
}
Decoded<Management<Configure>> decode_configure(const MessageView& msg) {
    return decode_mgmt<Configure>(msg, MsgType::configure, kConfigureBytes, false, [](Reader& r, Configure& v) {
        v.address = r.u8();
        const std::uint8_t p = r.u8();
        v.session = r.u16();
        v.cycle_rate_hz = r.u32();
        WireScales& s = v.scales;
        for (double* x : {&s.position, &s.joint_velocity, &s.linear_velocity, &s.angular_velocity, &s.gravity, &s.force,
                          &s.moment, &s.torque})
            *x = r.f64();
        if (v.address == kUnconfigured || v.address == kBroadcast || p > 1 || v.session == 0 || v.cycle_rate_hz == 0 ||
            v.cycle_rate_hz > kMaxCycleRateHz || !scales_valid(s))
            return Error::bad_field;
        v.profile = static_cast<Profile>(p);
        return Error::ok;
    });
}
Decoded<Management<Configure>> decode_configure(std::span<const std::uint8_t> msg) {
    return from_bytes<Configure>(msg, &decode_configure);
}

Encoded encode_state_command(std::span<std::uint8_t> out, const MessageContext& ctx, Profile profile,
                             std::uint8_t address, StateCommandCode v) {
    const auto c = static_cast<std::uint8_t>(v);
    if (c < 1 || c > 4) return {0, 0, Error::bad_field};
    return encode_mgmt(out, ctx, profile, MsgType::state_command, address, kStateCommandBytes, [&](Writer& w) { w.u8(c); });
}
Decoded<Management<StateCommandCode>> decode_state_command(const MessageView& msg) {
    return decode_mgmt<StateCommandCode>(msg, MsgType::state_command, kStateCommandBytes, false,
                                         [](Reader& r, StateCommandCode& v) {
        const std::uint8_t c = r.u8();
        if (c < 1 || c > 4) return Error::bad_field;
        v = static_cast<StateCommandCode>(c);
        return Error::ok;
    });
}
Decoded<Management<StateCommandCode>> decode_state_command(std::span<const std::uint8_t> msg) {
    return from_bytes<StateCommandCode>(msg, &decode_state_command);
}

Encoded encode_status_report(std::span<std::uint8_t> out, const MessageContext& ctx, Profile profile,
                             std::uint8_t address, const StatusReport& v) {
    if (!state_valid(static_cast<std::uint8_t>(v.state)) || static_cast<std::uint8_t>(v.reason) > 3 ||
        static_cast<std::uint8_t>(v.result) > 2)
        return {0, 0, Error::bad_field};
    return encode_mgmt(out, ctx, profile, MsgType::status_report, address, kStatusReportBytes, [&](Writer& w) {
        w.u8(static_cast<std::uint8_t>(v.state));
        w.u8(static_cast<std::uint8_t>(v.reason));
        w.u8(static_cast<std::uint8_t>(v.result));
        w.u8(0);
        w.u32(v.fault_bits);
        w.u32(v.saturation_count);
    });
}
Decoded<Management<StatusReport>> decode_status_report(const MessageView& msg) {
    return decode_mgmt<StatusReport>(msg, MsgType::status_report, kStatusReportBytes, false,
                                     [](Reader& r, StatusReport& v) {
        const std::uint8_t s = r.u8(), reason = r.u8(), result = r.u8();
        r.u8();
        v.fault_bits = r.u32();
        v.saturation_count = r.u32();
        if (!state_valid(s) || reason > 3 || result > 2) return Error::bad_field;
        v.state = static_cast<ModuleState>(s);
        v.reason = static_cast<ReportReason>(reason);
        v.result = static_cast<ReportResult>(result);
        return Error::ok;
    });
}
Decoded<Management<StatusReport>> decode_status_report(std::span<const std::uint8_t> msg) {
    return from_bytes<StatusReport>(msg, &decode_status_report);
}

Encoded encode_diagnostics_request(std::span<std::uint8_t> out, const MessageContext& ctx, Profile profile,
                                   std::uint8_t address) {
    return encode_mgmt(out, ctx, profile, MsgType::diagnostics_request, address, 0, [](Writer&) {});
}
Decoded<Management<Empty>> decode_diagnostics_request(const MessageView& msg) {
    return decode_mgmt<Empty>(msg, MsgType::diagnostics_request, 0, false, [](Reader&, Empty&) { return Error::ok; });
}
Decoded<Management<Empty>> decode_diagnostics_request(std::span<const std::uint8_t> msg) {
    return from_bytes<Empty>(msg, &decode_diagnostics_request);
}

Encoded encode_diagnostics_reply(std::span<std::uint8_t> out, const MessageContext& ctx, Profile profile,
                                 std::uint8_t address, const DiagnosticsReply& v) {
    if (!state_valid(static_cast<std::uint8_t>(v.state)) || (v.flags & ~(kDiagOwned | kDiagConfirmed)) != 0)
        return {0, 0, Error::bad_field};
    return encode_mgmt(out, ctx, profile, MsgType::diagnostics_reply, address, kDiagnosticsReplyBytes,
                       [&](Writer& w) {
        w.u8(static_cast<std::uint8_t>(v.state));
        w.u8(v.flags);
        w.u16(v.session);
        w.u32(v.fault_bits);
        w.u32(v.saturation_count);
        w.bytes(v.owner);
        w.u16(v.watchdog_periods);
        for (const std::uint32_t c : v.counters) w.u32(c);
    });
}
Decoded<Management<DiagnosticsReply>> decode_diagnostics_reply(const MessageView& msg) {
    return decode_mgmt<DiagnosticsReply>(msg, MsgType::diagnostics_reply, kDiagnosticsReplyBytes, false,
                                         [](Reader& r, DiagnosticsReply& v) {
        const std::uint8_t s = r.u8();
        v.flags = r.u8();
        v.session = r.u16();
        v.fault_bits = r.u32();
        v.saturation_count = r.u32();
        std::memcpy(v.owner.data(), r.bytes(6).data(), 6);
        v.watchdog_periods = r.u16();
        for (std::uint32_t& c : v.counters) c = r.u32();
        if (!state_valid(s) || (v.flags & ~(kDiagOwned | kDiagConfirmed)) != 0) return Error::bad_field;
        v.state = static_cast<ModuleState>(s);
        return Error::ok;
    });
}
Decoded<Management<DiagnosticsReply>> decode_diagnostics_reply(std::span<const std::uint8_t> msg) {
    return from_bytes<DiagnosticsReply>(msg, &decode_diagnostics_reply);
}

}  // namespace vdc::proto
