#include "vdcbus/station/station.hpp"

#include <algorithm>
#include <cstring>

#include "vdcbus/robot/key_file.hpp"
#include "vdcbus/rt/clock.hpp"

namespace vdc::station {
namespace {

constexpr std::size_t kBufferBytes = 2048;  // an Ethernet payload, or a reassembled CAN message

std::uint32_t random_token() {
    const proto::Nonce n = random_nonce();
    std::uint32_t t = 0;
    std::memcpy(&t, n.data(), sizeof t);
    return t;
}

}  // namespace

Station::Station(drv::Transport& transport, StationOptions options)
    : transport_(transport), o_(std::move(options)), token_(random_token()), tx_(kBufferBytes), rx_(kBufferBytes) {}

bool Station::send(const drv::Address& to, std::size_t length, std::string& why, const proto::Nonce* nonce) {
    if (o_.key) {
        const proto::Encoded e = proto::add_auth_tag(tx_, length, *o_.key, o_.identity.span(), nonce);
        if (!e.ok()) {
            why = "tagging failed: " + std::string(proto::to_string(e.error));
            return false;
        }
        length = e.length;
    }
    const drv::Status s = transport_.send(to, {tx_.data(), length});
    if (s != drv::Status::ok) {
        why = std::string("send failed: ") + drv::to_string(s);
        return false;
    }
    return true;
}

// A cycling master shows in its A requests (to the group) or, on the master's own interface,
// where its sends are not looped back to us, in the modules' A replies to it.
void Station::note(const proto::MessageView& v, const drv::Address& source, const drv::Address& destination) {
    const bool request = v.header.type == proto::MsgType::a_request;
    if (!request && v.header.type != proto::MsgType::a_reply) return;
    ++activity_.a_requests;
    activity_.master = request ? source : destination;
    activity_.session = v.header.session;
}

template <class Take>
bool Station::await(std::int64_t deadline, Take&& take) {
    for (;;) {
        drv::Received r;
        const drv::Status s = transport_.receive(rx_, deadline, r);
        if (s == drv::Status::timed_out) return false;
        if (s != drv::Status::ok) {
            if (rt::now_ns() >= deadline) return false;
            continue;  // truncated or a transient error: not an answer
        }
        const std::span<const std::uint8_t> bytes(rx_.data(), r.length);
        const auto m = proto::decode_message(bytes);
        if (!m.ok()) continue;
        note(m.value, r.source, r.destination);
        const bool answer_type = m.value.header.type == proto::MsgType::discovery_reply ||
                                 m.value.header.type == proto::MsgType::descriptor_read_reply ||
                                 m.value.header.type == proto::MsgType::diagnostics_reply ||
                                 m.value.header.type == proto::MsgType::status_report;
        if (!answer_type) continue;
        if (o_.key && proto::check_auth_tag(m.value, bytes, *o_.key, drv::station_bytes(r.source).span()) !=
                          proto::AuthCheck::ok) {
            ++activity_.refused_tags;
            continue;
        }
        if (take(m.value, r.source)) return true;
    }
}

void Station::listen(std::int64_t window_ns) {
    await(rt::now_ns() + window_ns, [](const proto::MessageView&, const drv::Address&) { return false; });
}

std::vector<FoundModule> Station::discover(std::int64_t window_ns) {
    std::vector<FoundModule> found;
    std::string why;
    const auto e = proto::encode_discovery_request(tx_, {0, 0, 1, {}}, o_.profile);
    if (!e.ok() || !send(o_.all, e.length, why)) return found;
    await(rt::now_ns() + window_ns, [&](const proto::MessageView& v, const drv::Address& source) {
        const auto d = proto::decode_discovery_reply(v);
        if (!d.ok()) return false;
        for (const FoundModule& m : found)
            if (m.station == source) return false;  // one answer per station
        FoundModule m;
        m.station = source;
        m.address = d.value.header.address;
        m.discovery = d.value.body;
        found.push_back(std::move(m));
        return false;  // keep listening: every module answers
    });
    std::sort(found.begin(), found.end(), [](const FoundModule& a, const FoundModule& b) {
        if (a.address != b.address) return a.address < b.address;
        return a.station.mac != b.station.mac ? a.station.mac < b.station.mac : a.station.can_id < b.station.can_id;
    });
    return found;
}

std::optional<proto::DiagnosticsReply> Station::diagnostics(const FoundModule& m, std::string& why) {
    for (int t = 0; t < o_.tries; ++t) {
        const std::uint32_t token = ++token_;
        const auto e = proto::encode_diagnostics_request(tx_, {token, 0, 1, {}}, o_.profile,
                                                         m.address == proto::kUnconfigured ? proto::kBroadcast : m.address);
        if (!e.ok() || !send(m.station, e.length, why)) return std::nullopt;
        std::optional<proto::DiagnosticsReply> got;
        await(rt::now_ns() + o_.reply_timeout_ns, [&](const proto::MessageView& v, const drv::Address& source) {
            if (source != m.station || v.header.type != proto::MsgType::diagnostics_reply || v.header.cycle != token)
                return false;
            const auto d = proto::decode_diagnostics_reply(v);
            if (!d.ok()) return false;
            got = d.value.body;
            return true;
        });
        if (got) return got;
    }
    why = "no DIAGNOSTICS_REPLY after " + std::to_string(o_.tries) + " tries (a module without it, or a keyed bus";
    why += o_.key ? " with another key)" : ": --auth-key)";
    return std::nullopt;
}

std::optional<std::string> Station::descriptor(const FoundModule& m, std::string& why) {
    std::string text;
    const std::uint32_t total = m.discovery.descriptor_length;
    if (total > 1u << 20) {
        why = "descriptor length " + std::to_string(total) + " bytes: more than 1 MiB, not read";
        return std::nullopt;
    }
    while (text.size() < total) {
        const auto offset = static_cast<std::uint32_t>(text.size());
        bool got = false;
        for (int t = 0; t < o_.tries && !got; ++t) {
            const auto e = proto::encode_descriptor_read_request(tx_, {0, 0, 1, {}}, o_.profile, m.address,
                                                                 {offset, o_.descriptor_chunk});
            if (!e.ok() || !send(m.station, e.length, why)) return std::nullopt;
            await(rt::now_ns() + o_.reply_timeout_ns, [&](const proto::MessageView& v, const drv::Address& source) {
                if (source != m.station) return false;
                const auto d = proto::decode_descriptor_read_reply(v);
                if (!d.ok() || d.value.body.offset != offset) return false;
                if (d.value.body.total_length != total || d.value.body.chunk.empty()) {
                    why = "the descriptor's length changed or a chunk was empty at offset " + std::to_string(offset);
                    return true;
                }
                text.append(reinterpret_cast<const char*>(d.value.body.chunk.data()), d.value.body.chunk.size());
                got = true;
                return true;
            });
            if (!why.empty()) return std::nullopt;
        }
        if (!got) {
            why = "no DESCRIPTOR_READ_REPLY for offset " + std::to_string(offset);
            return std::nullopt;
        }
    }
    return text;
}

std::optional<proto::StatusReport> Station::command(const FoundModule& m, proto::StateCommandCode code,
                                                    std::uint16_t session, std::string& why) {
    // With a key: the takeover RESET only, under the bus key with a nonce of ours (§3.7, §5.4).
    const proto::Nonce nonce = random_nonce();
    for (int t = 0; t < o_.tries; ++t) {
        const auto e = proto::encode_state_command(tx_, {++sequence_, session, 1, {}}, o_.profile, m.address, code);
        if (!e.ok() || !send(m.station, e.length, why, o_.key ? &nonce : nullptr)) return std::nullopt;
        std::optional<proto::StatusReport> got;
        await(rt::now_ns() + o_.reply_timeout_ns, [&](const proto::MessageView& v, const drv::Address& source) {
            if (source != m.station) return false;
            const auto r = proto::decode_status_report(v);
            if (!r.ok() || r.value.body.reason != proto::ReportReason::state_command_reply) return false;
            got = r.value.body;
            return true;
        });
        if (got) return got;
    }
    why = "no STATUS_REPORT answered the command after " + std::to_string(o_.tries) + " tries";
    return std::nullopt;
}

std::optional<std::string> command_refusal(const proto::DiagnosticsReply& d, const drv::StationBytes& station,
                                           proto::StateCommandCode code, bool keyed) {
    if (keyed && code != proto::StateCommandCode::reset)
        return "with keyed tags a module takes this command only under its session's module key, which only its "
               "master has (a RESET of a faulted module is the one command a station with the bus key can send)";
    const bool session = d.session != 0;
    std::array<std::uint8_t, 6> me{};
    std::copy_n(station.bytes.begin(), std::min<std::size_t>(station.size, 6), me.begin());
    // A module that was configured takes commands only from that station, its session on or not.
    if (session && d.owner != me)
        return "it takes commands only from the station that configured it (session " + std::to_string(d.session) +
               "), not from this one: run the tool on that station's interface";
    if (!session && code != proto::StateCommandCode::reset && code != proto::StateCommandCode::stop)
        return "it has never been configured: only a master's CONFIGURE gives it a session to enable";
    return std::nullopt;
}

}  // namespace vdc::station
