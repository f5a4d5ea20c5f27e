#include "tag_check.hpp"

#include <algorithm>
#include <cstdio>

#include "vdcbus/protocol/can.hpp"

namespace vdc::dump {
namespace {

using proto::MsgType;

Station mac_station(const proto::MacAddress& m) {
    Station s;
    std::copy(m.begin(), m.end(), s.bytes.begin());
    s.size = 6;
    return s;
}

Station byte_station(std::uint8_t b) {
    Station s;
    s.bytes[0] = b;
    s.size = 1;
    return s;
}

std::string session_text(std::uint16_t s) {
    char b[16];
    std::snprintf(b, sizeof b, "0x%04x", s);
    return b;
}

}  // namespace

Station sender_of(const DecodedFrame& f) {
    if (f.link == Link::ethernet) return mac_station(f.eth.src);
    return proto::can_id_from_master(f.can.id) ? byte_station(kCanMasterStation) : byte_station(proto::can_id_node(f.can.id));
}

std::optional<Station> receiver_of(const DecodedFrame& f) {
    if (f.link == Link::ethernet) {
        if (f.eth.dst[0] & 0x01) return std::nullopt;  // group address: all modules
        return mac_station(f.eth.dst);
    }
    if (!proto::can_id_from_master(f.can.id)) return byte_station(kCanMasterStation);
    const std::uint8_t node = proto::can_id_node(f.can.id);
    if (node == proto::kCanNodeAll) return std::nullopt;
    return byte_station(node);
}

TagChecker::Choice TagChecker::group_key(const Station& sender, std::uint16_t session) const {
    if (!configured_.contains(session))
        return {nullptr, TagVerdict::no_key, "no CONFIGURE of session " + session_text(session) + " in the capture"};
    // What a module does: it checks its master's group frames with the key of the session it is
    // in now, whatever session the frame claims, so an ended session's frame fails.
    if (auto cur = current_.find(sender); cur != current_.end()) {
        Choice c{&groups_.at({sender, cur->second}).key, TagVerdict::bad, ""};
        if (cur->second != session)
            c.why = "session " + session_text(session) + " is over (its master is in session " + session_text(cur->second) + ")";
        return c;
    }
    for (const auto& [k, g] : groups_)
        if (k.second == session) return {&g.key, TagVerdict::bad, "its sender opened no session: the group key of another station's session"};
    return {nullptr, TagVerdict::bad, "the CONFIGURE of session " + session_text(session) + " did not check"};
}

TagChecker::Choice TagChecker::module_key(const Station& module, std::uint16_t session, std::uint8_t address) const {
    if (!configured_.contains(session))
        return {nullptr, TagVerdict::no_key, "no CONFIGURE of session " + session_text(session) + " in the capture"};
    if (auto it = modules_.find(module); it != modules_.end()) {
        Choice c{&it->second.key, TagVerdict::bad, ""};
        if (it->second.session != session)
            c.why = "session " + session_text(session) + " is over (the module is in session " + session_text(it->second.session) + ")";
        return c;
    }
    // Not a station that accepted a CONFIGURE: another station's frame relayed as this one's?
    for (const auto& [st, m] : modules_)
        if (m.session == session && m.address == address)
            return {&m.key, TagVerdict::bad, "sent by another station than module " + std::to_string(address) + " of the session"};
    if (configure_failed_.contains(session) || acceptance_failed_.contains(module))
        return {nullptr, TagVerdict::bad, "the CONFIGURE of session " + session_text(session) + " or its acceptance did not check"};
    return {nullptr, TagVerdict::no_key,
            "the module's acceptance of the CONFIGURE of session " + session_text(session) + " is not in the capture"};
}

void TagChecker::learn(const DecodedFrame& f, const proto::MessageView& v, const Station& sender, bool checked) {
    if (f.header.type == MsgType::configure && f.configure && f.error == proto::Error::ok) {
        const std::uint16_t s = f.configure->session;
        configured_.insert(s);
        const auto to = receiver_of(f);
        if (!checked || !proto::carries_nonce(v) || !to) {
            configure_failed_.insert(s);
            return;
        }
        const proto::Nonce n = proto::nonce_of(v);
        GroupKey& g = groups_[{sender, s}];
        g.master_nonce = n;
        g.key = proto::derive_group_key(*bus_, s, n);
        current_[sender] = s;
        pending_[{*to, s}] = Pending{n, f.configure->address};
        return;
    }
    if (f.header.type != MsgType::status_report || !f.status_report || !proto::carries_nonce(v)) return;
    if (f.status_report->reason != proto::ReportReason::configure_reply ||
        f.status_report->result != proto::ReportResult::accepted)
        return;
    if (!checked) {
        acceptance_failed_.insert(sender);
        return;
    }
    const std::uint16_t s = f.header.session;
    const auto p = pending_.find({sender, s});
    if (p == pending_.end()) return;  // the CONFIGURE it accepts was not captured
    modules_[sender] = ModuleKey{s, p->second.address,
                                 proto::derive_module_key(*bus_, s, p->second.master_nonce, proto::nonce_of(v))};
    acceptance_failed_.erase(sender);
}

void TagChecker::check(DecodedFrame& f) {
    if (!f.crc_ok || f.message.empty()) return;
    const auto m = proto::decode_message(f.message);
    if (!m.ok()) return;
    const proto::MessageView& v = m.value;
    TagInfo& t = f.tag;
    t.tagged = (v.header.flags & proto::kFlagAuthTag) != 0;
    t.role = proto::key_role(v.header);
    if (t.tagged) {
        ++counts_.tagged;
        t.key_id = proto::key_id_of(v.header);
        t.has_nonce = proto::carries_nonce(v);
        if (t.has_nonce) t.nonce = proto::nonce_of(v);
        const std::size_t skip = t.has_nonce ? proto::kNonceBytes : 0;
        t.tag.assign(v.tag.begin() + static_cast<std::ptrdiff_t>(skip), v.tag.end());
    }
    if (!bus_) {
        if (t.tagged) {
            t.verdict = TagVerdict::unchecked;
            ++counts_.unchecked;
        }
        return;
    }
    const Station sender = sender_of(f);
    if (!t.tagged) {
        t.verdict = TagVerdict::untagged;
        ++counts_.untagged;
        learn(f, v, sender, false);
        return;
    }
    Choice c;
    switch (t.role) {
        case proto::KeyRole::bus: c.key = &*bus_; break;
        case proto::KeyRole::group: c = group_key(sender, v.header.session); break;
        case proto::KeyRole::module: {
            // The module's own frames, or the master's state command to it.
            const std::optional<Station> module = from_master(v.header.type) ? receiver_of(f) : sender;
            c = module ? module_key(*module, v.header.session, v.header.address)
                       : Choice{nullptr, TagVerdict::bad, "a module-keyed frame to no one station"};
            break;
        }
    }
    if (c.key == nullptr) {
        t.verdict = c.missing;
        t.why = c.why;
    } else {
        const proto::AuthCheck r = proto::check_auth_tag(v, f.message, *c.key, sender.span());
        t.verdict = r == proto::AuthCheck::ok ? TagVerdict::ok : TagVerdict::bad;
        if (r != proto::AuthCheck::ok) t.why = std::string(proto::to_string(r)) + (c.why.empty() ? "" : "; " + c.why);
    }
    switch (t.verdict) {
        case TagVerdict::ok: ++counts_.ok; break;
        case TagVerdict::bad: ++counts_.bad; break;
        default: ++counts_.no_key; break;
    }
    if (t.role == proto::KeyRole::bus) learn(f, v, sender, t.verdict == TagVerdict::ok);
}

}  // namespace vdc::dump
