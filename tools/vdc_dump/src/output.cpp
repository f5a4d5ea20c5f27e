#include "output.hpp"

#include "can_link.hpp"

#include <algorithm>
#include <cinttypes>
#include <cstdio>

namespace vdc::dump {
namespace {

using nlohmann::ordered_json;
using proto::MsgType;

std::string mac(const proto::MacAddress& m) {
    char s[18];
    std::snprintf(s, sizeof s, "%02x:%02x:%02x:%02x:%02x:%02x", m[0], m[1], m[2], m[3], m[4], m[5]);
    return s;
}

std::string timestamp(std::int64_t ns) {
    char s[40];
    const std::int64_t sec = ns / 1000000000, frac = ns % 1000000000;
    std::snprintf(s, sizeof s, "%" PRId64 ".%09" PRId64, sec, frac < 0 ? -frac : frac);
    return s;
}

std::string hex_id(std::uint32_t id, bool extended) {
    char s[16];
    std::snprintf(s, sizeof s, extended ? "0x%08x" : "0x%03x", id);
    return s;
}

const char* can_function_name(std::uint8_t f) {
    static const char* const names[] = {"STATE_COMMAND", "STATUS_REPORT", "D", "B", "A_REQUEST",
                                        "A_REPLY", "C_REPLY", "MGMT_REQUEST", "MGMT_REPLY"};
    return f < 9 ? names[f] : "?";
}

// "can 0x105 (A_REPLY, node 5, 4 segments, FD BRS)": the identifier is the sender's identity.
std::string can_identity_text(const DecodedFrame& f) {
    const CanInfo& c = f.can;
    const bool ext = (c.raw_id & kCanEffFlag) != 0;
    std::string s = "can " + hex_id(c.id, ext);
    if (c.event == CanEvent::not_vdc) return s;
    char b[128];
    std::snprintf(b, sizeof b, " (%s, node %u", can_function_name(proto::can_id_function(c.id)), proto::can_id_node(c.id));
    s += b;
    if (c.segments != 1) {
        std::snprintf(b, sizeof b, ", %zu segments", c.segments);
        s += b;
    }
    if (c.fd) s += (c.fd_flags & kCanFdBrs) ? ", FD BRS" : ", FD";
    return s + ")";
}

template <class V>
ordered_json vec(const V& v, int from, int n) {
    ordered_json a = ordered_json::array();
    for (int i = 0; i < n; ++i) a.push_back(v[from + i]);
    return a;
}

std::string vtext(const double* v, int n) {
    std::string s = "(";
    char b[32];
    for (int i = 0; i < n; ++i) {
        std::snprintf(b, sizeof b, "%s%.6g", i ? ", " : "", v[i]);
        s += b;
    }
    return s + ")";
}

ordered_json package_json(const DecodedFrame& f, const Package& p) {
    ordered_json j;
    j["address"] = p.address;
    j["status"] = p.status;
    j["saturated"] = (p.status & proto::kPkgSaturated) != 0;
    j["fault"] = (p.status & proto::kPkgFault) != 0;
    j["enabled"] = (p.status & proto::kPkgEnabled) != 0;
    switch (f.exchange) {
        case proto::Exchange::A:
            j["joint_position_rad"] = p.a.joint_position;
            if (p.a.has_joint_velocity) j["joint_velocity_rad_s"] = p.a.joint_velocity;
            break;
        case proto::Exchange::B:
            j["velocity_linear_m_s"] = vec(p.b.velocity, 0, 3);
            j["velocity_angular_rad_s"] = vec(p.b.velocity, 3, 3);
            j["required_velocity_linear_m_s"] = vec(p.b.required_velocity, 0, 3);
            j["required_velocity_angular_rad_s"] = vec(p.b.required_velocity, 3, 3);
            j["required_joint_velocity_rad_s"] = p.b.required_joint_velocity;
            j["gravity_up_m_s2"] = vec(p.b.gravity_up, 0, 3);
            if (p.b.has_required_acceleration) {
                j["required_acceleration_linear_m_s2"] = vec(p.b.required_acceleration, 0, 3);
                j["required_acceleration_angular_rad_s2"] = vec(p.b.required_acceleration, 3, 3);
                j["required_joint_acceleration_rad_s2"] = p.b.required_joint_acceleration;
            }
            break;
        case proto::Exchange::C:
            j["required_net_force_N"] = vec(p.c.required_net_force, 0, 3);
            j["required_net_moment_Nm"] = vec(p.c.required_net_force, 3, 3);
            break;
        case proto::Exchange::D: j["projection_torque_Nm"] = p.d.projection_torque; break;
    }
    return j;
}

std::string package_text(const DecodedFrame& f, const Package& p) {
    char b[512];
    std::string flags;
    if (p.status & proto::kPkgEnabled) flags += " enabled";
    if (p.status & proto::kPkgFault) flags += " FAULT";
    if (p.status & proto::kPkgSaturated) flags += " SATURATED";
    std::string s;
    std::snprintf(b, sizeof b, "  module %u [0x%02x%s]", p.address, p.status, flags.c_str());
    s = b;
    switch (f.exchange) {
        case proto::Exchange::A:
            std::snprintf(b, sizeof b, " q %.9g rad", p.a.joint_position);
            s += b;
            if (p.a.has_joint_velocity) {
                std::snprintf(b, sizeof b, ", qdot %.9g rad/s", p.a.joint_velocity);
                s += b;
            }
            break;
        case proto::Exchange::B:
            s += " V " + vtext(p.b.velocity.data(), 3) + " m/s " + vtext(p.b.velocity.data() + 3, 3) + " rad/s";
            s += ", V_r " + vtext(p.b.required_velocity.data(), 3) + " m/s " +
                 vtext(p.b.required_velocity.data() + 3, 3) + " rad/s";
            std::snprintf(b, sizeof b, ", qdot_r %.6g rad/s", p.b.required_joint_velocity);
            s += b;
            s += ", g_up " + vtext(p.b.gravity_up.data(), 3) + " m/s^2";
            if (p.b.has_required_acceleration) {
                s += ", dV_r " + vtext(p.b.required_acceleration.data(), 3) + " m/s^2 " +
                     vtext(p.b.required_acceleration.data() + 3, 3) + " rad/s^2";
                std::snprintf(b, sizeof b, ", qddot_r %.6g rad/s^2", p.b.required_joint_acceleration);
                s += b;
            }
            break;
        case proto::Exchange::C:
            s += " F_r " + vtext(p.c.required_net_force.data(), 3) + " N " + vtext(p.c.required_net_force.data() + 3, 3) +
                 " N*m";
            break;
        case proto::Exchange::D:
            std::snprintf(b, sizeof b, " D %.6g N*m", p.d.projection_torque);
            s += b;
            break;
    }
    return s;
}

// DISCOVERY_REPLY's profile bits: "compact16,full32"; unknown bits as "bitN".
std::string profiles_text(std::uint8_t bits) {
    std::string s;
    for (int b = 0; b < 8; ++b) {
        if (!(bits & (1u << b))) continue;
        if (!s.empty()) s += ",";
        s += (1u << b) == proto::kProfileCompact16Bit ? std::string("compact16")
             : (1u << b) == proto::kProfileFull32Bit  ? std::string("full32")
                                                      : "bit" + std::to_string(b);
    }
    return s.empty() ? "none" : s;
}

// A fixed text field in quotes; control bytes, quotes and backslashes as \xNN (a module's
// name is whatever bytes it sent).
std::string text_field(const char* data, std::size_t n) {
    std::string s = "\"";
    for (std::size_t i = 0; i < n; ++i) {
        const unsigned char c = static_cast<unsigned char>(data[i]);
        if (c < 0x20 || c == 0x7f || c == '"' || c == '\\') {
            char e[8];
            std::snprintf(e, sizeof e, "\\x%02x", c);
            s += e;
        } else {
            s += static_cast<char>(c);
        }
    }
    return s + "\"";
}

ordered_json scales_json(const proto::WireScales& w) {
    return ordered_json{{"position_rad", w.position},           {"joint_velocity_rad_s", w.joint_velocity},
                        {"linear_velocity_m_s", w.linear_velocity}, {"angular_velocity_rad_s", w.angular_velocity},
                        {"gravity_m_s2", w.gravity},             {"force_N", w.force},
                        {"moment_Nm", w.moment},                 {"torque_Nm", w.torque}};
}

template <class Bytes>
std::string hex(const Bytes& b) {
    std::string s;
    char c[3];
    for (const auto x : b) {
        std::snprintf(c, sizeof c, "%02x", x);
        s += c;
    }
    return s;
}

ordered_json management_json(const DecodedFrame& f) {
    ordered_json j = ordered_json::object();
    if (f.discovery_reply) {
        const auto& d = *f.discovery_reply;
        j["name"] = std::string(d.name.data(), proto::fixed_text_length(d.name));
        j["serial"] = std::string(d.serial.data(), proto::fixed_text_length(d.serial));
        char v[48];
        std::snprintf(v, sizeof v, "%u.%u.%u", d.firmware_major, d.firmware_minor, d.firmware_patch);
        j["firmware"] = v;
        j["descriptor_length"] = d.descriptor_length;
        std::string h;
        for (auto x : d.descriptor_hash) {
            char c[3];
            std::snprintf(c, sizeof c, "%02x", x);
            h += c;
        }
        j["descriptor_hash"] = h;
        j["profiles"] = d.profiles;
        j["profile_names"] = profiles_text(d.profiles);
        j["state"] = state_name(static_cast<unsigned>(d.state), false);
    }
    if (f.descriptor_read_request) {
        j["offset"] = f.descriptor_read_request->offset;
        j["length"] = f.descriptor_read_request->length;
    }
    if (f.descriptor_read_reply) {
        j["offset"] = f.descriptor_read_reply->offset;
        j["total_length"] = f.descriptor_read_reply->total_length;
        j["chunk_length"] = f.chunk_text.size();
    }
    if (f.configure) {
        j["address"] = f.configure->address;
        j["profile"] = proto::to_string(f.configure->profile);
        j["session"] = f.configure->session;
        j["cycle_rate_hz"] = f.configure->cycle_rate_hz;
        j["scales"] = scales_json(f.configure->scales);
    }
    if (f.state_command) j["command"] = proto::to_string(*f.state_command);
    if (f.status_report) {
        j["state"] = state_name(static_cast<unsigned>(f.status_report->state), false);
        j["reason"] = static_cast<int>(f.status_report->reason);
        j["reason_name"] = proto::to_string(f.status_report->reason);
        j["result"] = static_cast<int>(f.status_report->result);
        j["result_name"] = proto::to_string(f.status_report->result);
        j["fault_bits"] = f.status_report->fault_bits;
        j["faults"] = proto::fault_text(f.status_report->fault_bits);
        j["saturation_count"] = f.status_report->saturation_count;
    }
    if (f.diagnostics_reply) {
        const proto::DiagnosticsReply& d = *f.diagnostics_reply;
        j["state"] = state_name(static_cast<unsigned>(d.state), false);
        j["owned"] = (d.flags & proto::kDiagOwned) != 0;
        j["confirmed"] = (d.flags & proto::kDiagConfirmed) != 0;
        j["session"] = d.session;
        j["fault_bits"] = d.fault_bits;
        j["faults"] = proto::fault_text(d.fault_bits);
        j["saturation_count"] = d.saturation_count;
        j["owner"] = hex(d.owner);
        j["watchdog_periods"] = d.watchdog_periods;
        ordered_json c;
        for (std::size_t i = 0; i < proto::diag::count; ++i) c[proto::diagnostic_counter_name(i)] = d.counters[i];
        j["counters"] = c;
    }
    return j;
}

// The management body for people: " name \"m1\" serial ... state unconfigured" ("" if none).
std::string management_text(const DecodedFrame& f) {
    char b[512];
    if (f.discovery_reply) {
        const auto& d = *f.discovery_reply;
        std::string hash;
        for (std::size_t i = 0; i < 4; ++i) {
            char c[3];
            std::snprintf(c, sizeof c, "%02x", d.descriptor_hash[i]);
            hash += c;
        }
        std::snprintf(b, sizeof b, " firmware %u.%u.%u descriptor %u bytes hash %s... profiles %s state %s",
                      d.firmware_major, d.firmware_minor, d.firmware_patch, d.descriptor_length, hash.c_str(),
                      profiles_text(d.profiles).c_str(), state_name(static_cast<unsigned>(d.state), false));
        return " name " + text_field(d.name.data(), proto::fixed_text_length(d.name)) + " serial " +
               text_field(d.serial.data(), proto::fixed_text_length(d.serial)) + b;
    }
    if (f.descriptor_read_request) {
        std::snprintf(b, sizeof b, " offset %u length %u", f.descriptor_read_request->offset,
                      f.descriptor_read_request->length);
        return b;
    }
    if (f.descriptor_read_reply) {
        std::snprintf(b, sizeof b, " offset %u length %zu of %u", f.descriptor_read_reply->offset, f.chunk_text.size(),
                      f.descriptor_read_reply->total_length);
        return b;
    }
    if (f.configure) {
        const proto::Configure& c = *f.configure;
        const proto::WireScales& w = c.scales;
        std::snprintf(b, sizeof b,
                      " address %u profile %s session 0x%04x rate %u Hz scales q %.6g rad, qdot %.6g rad/s, v %.6g m/s, "
                      "w %.6g rad/s, g %.6g m/s^2, f %.6g N, m %.6g N*m, D %.6g N*m",
                      c.address, std::string(proto::to_string(c.profile)).c_str(), c.session, c.cycle_rate_hz,
                      w.position, w.joint_velocity, w.linear_velocity, w.angular_velocity, w.gravity, w.force, w.moment,
                      w.torque);
        return b;
    }
    if (f.state_command) return std::string(" command ") + proto::to_string(*f.state_command);
    if (f.status_report) {
        const proto::StatusReport& r = *f.status_report;
        std::snprintf(b, sizeof b, " state %s reason %s result %s faults %s saturations %u",
                      state_name(static_cast<unsigned>(r.state), false), proto::to_string(r.reason), proto::to_string(r.result),
                      proto::fault_text(r.fault_bits).c_str(), r.saturation_count);
        return b;
    }
    if (f.diagnostics_reply) {
        const proto::DiagnosticsReply& d = *f.diagnostics_reply;
        std::snprintf(b, sizeof b, " state %s faults %s session 0x%04x (%s) owner %s watchdog %u saturations %u",
                      state_name(static_cast<unsigned>(d.state), false), proto::fault_text(d.fault_bits).c_str(),
                      d.session, (d.flags & proto::kDiagOwned) ? "on" : "ended", hex(d.owner).c_str(),
                      d.watchdog_periods, d.saturation_count);
        std::string s = b;
        for (std::size_t i = 0; i < proto::diag::count; ++i)
            s += " " + std::string(proto::diagnostic_counter_name(i)) + "=" + std::to_string(d.counters[i]);
        return s;
    }
    return "";
}

// The tag as TagChecker described and judged it; null when the CRC failed (trailer untrusted).
ordered_json tag_json(const DecodedFrame& f) {
    if (!f.crc_ok) return nullptr;
    const TagInfo& t = f.tag;
    ordered_json j;
    j["tagged"] = t.tagged;
    if (t.tagged) {
        j["key_id"] = t.key_id;
        j["role"] = proto::to_string(t.role);
        j["nonce"] = t.has_nonce ? ordered_json(hex(t.nonce)) : ordered_json(nullptr);
        j["tag"] = hex(t.tag);
    }
    j["verdict"] = t.verdict == TagVerdict::none ? ordered_json(nullptr) : ordered_json(tag_verdict_name(t.verdict));
    if (!t.why.empty()) j["why"] = t.why;
    return j;
}

// " tag ok (key 1, nonce, bus key)", " tag bad (key 1, group key: bad tag)", " untagged", "".
std::string tag_text(const DecodedFrame& f) {
    const TagInfo& t = f.tag;
    if (!f.crc_ok) return "";
    if (!t.tagged) return t.verdict == TagVerdict::untagged ? " untagged" : "";
    const char* v = t.verdict == TagVerdict::no_key ? "no key" : tag_verdict_name(t.verdict);
    std::string s = std::string(" tag ") + v + " (key " + std::to_string(t.key_id) + (t.has_nonce ? ", nonce, " : ", ") +
                    proto::to_string(t.role) + " key";
    if (!t.why.empty()) s += ": " + t.why;
    return s + ")";
}

}  // namespace

std::string timestamp_text(std::int64_t ns) { return timestamp(ns); }

ordered_json frame_json(const DecodedFrame& f) {
    ordered_json j;
    j["ts"] = timestamp(f.timestamp_ns);
    j["link"] = f.link == Link::can ? "can" : "ethernet";
    j["captured"] = f.captured;
    j["length"] = f.wire_length;
    if (f.link == Link::can) {
        const CanInfo& c = f.can;
        const bool ext = (c.raw_id & kCanEffFlag) != 0;
        j["can_id"] = hex_id(c.id, ext);
        j["event"] = c.event == CanEvent::message ? "message" : c.event == CanEvent::not_vdc ? "not_vdc" : "segment_error";
        if (c.event == CanEvent::not_vdc) {
            j["extended"] = ext;
            j["remote"] = (c.raw_id & kCanRtrFlag) != 0;
            j["error_frame"] = (c.raw_id & kCanErrFlag) != 0;
            j["fd"] = c.fd;
            return j;
        }
        j["can_function"] = proto::can_id_function(c.id);
        j["can_node"] = proto::can_id_node(c.id);
        j["fd"] = c.fd;
        j["brs"] = (c.fd_flags & kCanFdBrs) != 0;
        j["segments"] = c.segments;
        j["first_segment_ts"] = timestamp(c.first_segment_ns);
        if (c.event == CanEvent::segment_error) {
            j["error"] = segment_error_name(c.segment_error);
            j["segment_index"] = c.segment_index;
            j["message_lost"] = c.message_lost;
            return j;
        }
        j["identity_ok"] = c.identity_checked ? ordered_json(c.identity_ok) : ordered_json(nullptr);
        if (c.identity_checked && !c.identity_ok) {
            if (c.identity_error == proto::Error::ok) j["expected_can_id"] = hex_id(c.expected_id, false);
            else j["identity_error"] = std::string(proto::to_string(c.identity_error));
        }
    }
    if (f.ethernet_ok) {
        j["src"] = mac(f.eth.src);
        j["dst"] = mac(f.eth.dst);
        char e[8];
        std::snprintf(e, sizeof e, "0x%04x", f.eth.ethertype);
        j["ethertype"] = e;
    }
    if (f.header_read) {
        const proto::Header& h = f.header;
        if (f.type_known) j["type"] = type_name(h.type);
        else j["type"] = nullptr;
        if (f.type_known) j["type_code"] = static_cast<int>(h.type);
        j["version"] = h.version;
        j["flags"] = h.flags;
        j["address"] = h.address;
        j["cycle"] = h.cycle;
        j["session"] = h.session;
        j["status"] = h.status;
        const bool m = f.type_known && from_master(h.type);
        j["status_bits"] = ordered_json{{"state", h.status & proto::kStatusStateMask},
                                        {"state_name", state_name(h.status & proto::kStatusStateMask, m)},
                                        {"fault", (h.status & proto::kStatusFault) != 0},
                                        {"saturated", (h.status & proto::kStatusSaturated) != 0}};
        j["payload_length"] = h.payload_length;
        if (f.type_known && f.error != proto::Error::bad_profile) j["profile"] = proto::to_string(h.profile);
        j["tag_length"] = h.tag_length;
    }
    j["crc_ok"] = f.crc_checked ? ordered_json(f.crc_ok) : ordered_json(nullptr);
    j["error"] = f.error == proto::Error::ok ? ordered_json(nullptr) : ordered_json(std::string(proto::to_string(f.error)));
    if (f.header_read) j["auth"] = tag_json(f);
    if (f.cyclic && f.crc_ok) {
        if (f.header.type == MsgType::a_request || f.header.type == MsgType::b || f.header.type == MsgType::d) {
            j["first"] = f.first;
            j["count"] = f.count;
        }
        ordered_json pk = ordered_json::array();
        for (const Package& p : f.packages) pk.push_back(package_json(f, p));
        j["packages"] = pk;
    } else if (f.crc_ok) {
        j["body"] = management_json(f);
    }
    return j;
}

std::string frame_text(const DecodedFrame& f) { return frame_text(f, timestamp(f.timestamp_ns)); }

std::string frame_text(const DecodedFrame& f, const std::string& stamp) {
    std::string s = frame_body_text(f);
    // Every part after the stamp starts with a space; without a stamp the line starts with it.
    return stamp.empty() ? s.substr(1) : stamp + s;
}

std::string frame_body_text(const DecodedFrame& f) {
    char b[512];
    std::string s;
    if (f.link == Link::can) {
        const CanInfo& c = f.can;
        s += " " + can_identity_text(f);
        if (c.event == CanEvent::not_vdc) {
            const char* what = (c.raw_id & kCanErrFlag)   ? "error frame"
                               : (c.raw_id & kCanRtrFlag) ? "remote frame"
                               : (c.raw_id & kCanEffFlag) ? "extended frame"
                                                          : "function beyond 8";
            std::snprintf(b, sizeof b, " %s, not vdc (%zu bytes)", what, f.wire_length);
            return s + b;
        }
        if (c.event == CanEvent::segment_error) {
            if (c.segment_error == SegmentError::unfinished_at_end) {
                std::snprintf(b, sizeof b, " capture ended inside a message (%zu segments since %s)", c.segments,
                              timestamp(c.first_segment_ns).c_str());
            } else if (c.segment_error == SegmentError::lost_last_segment) {
                std::snprintf(b, sizeof b, " SEGMENT ERROR lost_last_segment: a new message started; the one since %s "
                              "(%zu segments) never got its last segment: lost", timestamp(c.first_segment_ns).c_str(), c.segments);
            } else {
                std::snprintf(b, sizeof b, " SEGMENT ERROR %s at index %u%s", segment_error_name(c.segment_error),
                              c.segment_index, c.message_lost ? ": message lost" : " (rest of a message already lost)");
            }
            return s + b;
        }
        if (!f.header_read) {
            std::snprintf(b, sizeof b, " vdc message too short (%zu bytes reassembled): %s", f.captured,
                          std::string(proto::to_string(f.error)).c_str());
            return s + b;
        }
    } else {
        if (!f.ethernet_ok) {
            std::snprintf(b, sizeof b, " runt frame (%zu bytes): %s", f.captured, std::string(proto::to_string(f.error)).c_str());
            return s + b;
        }
        s += " " + mac(f.eth.src) + " > " + mac(f.eth.dst);
        if (!f.is_vdc) {
            std::snprintf(b, sizeof b, " ethertype 0x%04x, not vdc (%zu bytes)", f.eth.ethertype, f.wire_length);
            return s + b;
        }
        if (!f.header_read) {
            std::snprintf(b, sizeof b, " vdc message too short (%zu bytes after the Ethernet header): %s",
                          f.captured - proto::kEthHeaderBytes, std::string(proto::to_string(f.error)).c_str());
            return s + b;
        }
    }
    const proto::Header& h = f.header;
    const bool m = f.type_known && from_master(h.type);
    std::string status = state_name(h.status & proto::kStatusStateMask, m);
    if (h.status & proto::kStatusFault) status += ",FAULT";
    if (h.status & proto::kStatusSaturated) status += ",SATURATED";
    std::snprintf(b, sizeof b, " %s cycle %u addr 0x%02x session 0x%04x status 0x%04x [%s] %s P=%u T=%u",
                  f.type_known ? type_name(h.type) : "UNKNOWN_TYPE", h.cycle, h.address, h.session, h.status,
                  status.c_str(), f.type_known && f.error != proto::Error::bad_profile ? proto::to_string(h.profile).data() : "?",
                  h.payload_length, h.tag_length);
    s += b;
    s += f.crc_checked ? (f.crc_ok ? " crc ok" : " CRC ERROR") : "";
    s += tag_text(f);
    if (f.error != proto::Error::ok) s += " error " + std::string(proto::to_string(f.error));
    if (f.captured < f.wire_length) {
        std::snprintf(b, sizeof b, " (record cut: %zu of %zu bytes)", f.captured, f.wire_length);
        s += b;
    }
    if (f.link == Link::can && f.can.identity_checked && !f.can.identity_ok) {
        if (f.can.identity_error == proto::Error::ok)
            std::snprintf(b, sizeof b, " IDENTITY MISMATCH: its type and address belong on 0x%03x (dropped by the receiver)",
                          f.can.expected_id);
        else
            std::snprintf(b, sizeof b, " IDENTITY MISMATCH: no CAN identifier for it (%s; dropped by the receiver)",
                          std::string(proto::to_string(f.can.identity_error)).c_str());
        s += b;
    }
    if (!f.crc_ok) return s;
    if (f.cyclic) {
        if (h.type == MsgType::a_request || h.type == MsgType::b || h.type == MsgType::d) {
            std::snprintf(b, sizeof b, " modules %u..%u", f.first, unsigned(f.first) + f.count - (f.count ? 1 : 0));
            s += b;
        }
        for (const Package& p : f.packages) s += "\n" + package_text(f, p);
    } else if (f.error == proto::Error::ok) {
        s += management_text(f);
    }
    return s;
}

namespace {

ordered_json pct_json(const std::vector<double>& v) {
    const Percentiles p = percentiles(v);
    return ordered_json{{"n", p.n}, {"p50", p.p50}, {"p99", p.p99}, {"max", p.max}, {"min", p.min}, {"mean", p.mean}};
}

// Ten equal bins from the smallest to the largest sample, bar lengths scaled to 40 chars.
std::string histogram(const char* title, const std::vector<double>& v) {
    std::string s = std::string(title) + "\n";
    if (v.empty()) return s + "  (no samples)\n";
    const auto [lo_it, hi_it] = std::minmax_element(v.begin(), v.end());
    const double lo = *lo_it, hi = *hi_it;
    constexpr int kBins = 10;
    const double w = hi > lo ? (hi - lo) / kBins : 1.0;
    std::size_t counts[kBins] = {};
    for (double x : v) {
        int i = static_cast<int>((x - lo) / w);
        counts[std::clamp(i, 0, kBins - 1)]++;
    }
    const std::size_t peak = *std::max_element(counts, counts + kBins);
    char b[160];
    for (int i = 0; i < kBins; ++i) {
        if (hi == lo && i > 0) break;
        const int bar = peak ? static_cast<int>(40.0 * static_cast<double>(counts[i]) / static_cast<double>(peak) + 0.5) : 0;
        std::snprintf(b, sizeof b, "  %10.1f - %10.1f us %8zu |%s\n", lo + i * w, hi == lo ? hi : lo + (i + 1) * w,
                      counts[i], std::string(static_cast<std::size_t>(bar), '#').c_str());
        s += b;
    }
    return s;
}

std::string pct_text(const std::vector<double>& v) {
    const Percentiles p = percentiles(v);
    char b[160];
    if (p.n == 0) return "n 0";
    std::snprintf(b, sizeof b, "n %zu, p50 %.1f us, p99 %.1f us, max %.1f us", p.n, p.p50, p.p99, p.max);
    return b;
}

}  // namespace

ordered_json summary_json(const Summary& s) {
    ordered_json j;
    j["frames"] = s.frames;
    j["other_frames"] = s.other_frames;
    j["vdc_messages"] = s.vdc_messages;
    j["management_messages"] = s.management_messages;
    j["undecodable"] = s.undecodable;
    j["cycles"] = s.cycles;
    j["complete_cycles"] = s.complete_cycles;
    j["incomplete_cycles"] = s.incomplete_cycles;
    j["comm_us"] = pct_json(s.comm_us);
    std::uint64_t lost = 0, dup = 0, crc = 0, near = 0;
    ordered_json mods = ordered_json::object();
    for (const auto& [a, m] : s.modules) {
        ordered_json mj;
        mj["a_replies"] = m.a_replies;
        mj["c_replies"] = m.c_replies;
        mj["lost"] = m.lost_a + m.lost_c;
        mj["lost_a_reply"] = m.lost_a;
        mj["lost_c_reply"] = m.lost_c;
        mj["duplicate"] = m.duplicate;
        mj["out_of_order"] = m.out_of_order;
        mj["late"] = m.late;
        mj["near_deadline"] = m.near_deadline;
        mj["crc_errors"] = m.crc_errors;
        mj["decode_errors"] = m.decode_errors;
        mj["saturated_packages"] = m.saturated;
        if (s.can) {
            mj["identity_mismatch"] = m.identity_mismatch;
            mj["segment_errors"] = m.segment_errors;
            mj["messages_lost_in_segments"] = m.messages_lost;
        }
        mj["reply_latency_us"] = pct_json(m.a_latency_us);
        mj["c_reply_latency_us"] = pct_json(m.c_latency_us);
        mods[std::to_string(a)] = mj;
        lost += m.lost_a + m.lost_c;
        dup += m.duplicate;
        crc += m.crc_errors;
        near += m.near_deadline;
    }
    j["modules"] = mods;
    j["master"] = ordered_json{{"a_requests", s.master.a_requests}, {"b_frames", s.master.b_frames},
                               {"d_frames", s.master.d_frames},     {"duplicate", s.master.duplicate},
                               {"out_of_order", s.master.out_of_order}, {"crc_errors", s.master.crc_errors},
                               {"decode_errors", s.master.decode_errors}, {"missing_b", s.master.missing_b},
                               {"missing_d", s.master.missing_d}};
    if (s.can) {
        j["master"]["identity_mismatch"] = s.master.identity_mismatch;
        j["master"]["segment_errors"] = s.master.segment_errors;
        j["master"]["messages_lost_in_segments"] = s.master.messages_lost;
        const CanStats& c = s.can_stats;
        j["can"] = ordered_json{{"messages", c.messages},
                                {"segments", c.segments},
                                {"multi_segment_messages", c.multi_segment_messages},
                                {"not_vdc_frames", c.not_vdc_frames},
                                {"segment_errors", c.segment_errors},
                                {"segment_out_of_order", c.out_of_order},
                                {"segment_without_start", c.without_start},
                                {"lost_last_segment", c.lost_last_segment},
                                {"too_long", c.too_long},
                                {"no_slot", c.no_slot},
                                {"empty_frames", c.empty_frames},
                                {"messages_lost", c.messages_lost},
                                {"unfinished_at_end", c.unfinished_at_end},
                                {"identity_mismatch", c.identity_mismatch}};
    }
    j["link"] = s.can ? "can" : "ethernet";
    j["auth"] = ordered_json{{"key", s.auth_key},      {"tagged", s.auth.tagged},     {"ok", s.auth.ok},
                             {"bad", s.auth.bad},      {"no_key", s.auth.no_key},     {"untagged", s.auth.untagged},
                             {"unchecked", s.auth.unchecked}};
    j["lost_replies"] = lost;
    j["duplicates"] = dup + s.master.duplicate;
    j["crc_errors"] = crc + s.master.crc_errors;
    j["near_deadline_replies"] = near;
    j["deadlines_us"] = ordered_json{{"a", s.a_deadline_us}, {"c", s.c_deadline_us}, {"margin", s.margin_us}};
    ordered_json pc = ordered_json::array();
    for (const CycleReport& r : s.per_cycle) {
        ordered_json cj;
        cj["cycle"] = r.cycle;
        cj["complete"] = r.complete;
        cj["comm_us"] = r.comm_us >= 0 ? ordered_json(r.comm_us) : ordered_json(nullptr);
        ordered_json al = ordered_json::object(), cl = ordered_json::object();
        for (const auto& [a, us] : r.a_latency_us) al[std::to_string(a)] = us;
        for (const auto& [a, us] : r.c_latency_us) cl[std::to_string(a)] = us;
        cj["reply_latency_us"] = al;
        cj["c_reply_latency_us"] = cl;
        if (!r.lost_a.empty()) cj["lost_a_reply"] = r.lost_a;
        if (!r.lost_c.empty()) cj["lost_c_reply"] = r.lost_c;
        if (r.cut_by_capture_end) cj["cut_by_capture_end"] = true;
        if (r.stopped_by_master) cj["stopped_by_master"] = true;
        pc.push_back(cj);
    }
    j["per_cycle"] = pc;
    return j;
}

std::string summary_text(const Summary& s) {
    std::string o;
    char b[512];
    o += "per cycle (comm = A request -> last D; A = A reply - A request; C = C reply - its B frame):\n";
    for (const CycleReport& r : s.per_cycle) {
        std::snprintf(b, sizeof b, "  cycle %10u %-10s", r.cycle, r.complete ? "complete" : "INCOMPLETE");
        o += b;
        if (r.comm_us >= 0) {
            std::snprintf(b, sizeof b, " comm %9.1f us", r.comm_us);
            o += b;
        } else {
            o += " comm         - us";
        }
        for (const auto& [a, us] : r.a_latency_us) {
            std::snprintf(b, sizeof b, "  m%u A %.1f", a, us);
            o += b;
            if (auto it = r.c_latency_us.find(a); it != r.c_latency_us.end()) {
                std::snprintf(b, sizeof b, " C %.1f", it->second);
                o += b;
            }
        }
        for (auto a : r.lost_a) o += "  m" + std::to_string(a) + " A LOST";
        for (auto a : r.lost_c) o += "  m" + std::to_string(a) + " C LOST";
        if (r.cut_by_capture_end) o += "  (capture ended in this cycle)";
        if (r.stopped_by_master) o += "  (master stopped the arm in this cycle)";
        o += "\n";
    }
    std::snprintf(b, sizeof b,
                  "\n%" PRIu64 " frames (%" PRIu64 " vdc, %" PRIu64 " other, %" PRIu64 " management, %" PRIu64
                  " undecodable)\n%" PRIu64 " cycles: %" PRIu64 " complete, %" PRIu64 " incomplete\n",
                  s.frames, s.vdc_messages, s.other_frames, s.management_messages, s.undecodable, s.cycles,
                  s.complete_cycles, s.incomplete_cycles);
    o += b;
    o += "communication time: " + pct_text(s.comm_us) + "\n";
    if (s.auth_key) {
        std::snprintf(b, sizeof b,
                      "tags (--auth-key): %" PRIu64 " tagged: ok %" PRIu64 ", bad %" PRIu64 ", no key %" PRIu64
                      "; untagged %" PRIu64 "\n",
                      s.auth.tagged, s.auth.ok, s.auth.bad, s.auth.no_key, s.auth.untagged);
        o += b;
    } else if (s.auth.tagged) {
        std::snprintf(b, sizeof b, "tags: %" PRIu64 " tagged, unchecked (give the bus key: --auth-key)\n", s.auth.tagged);
        o += b;
    }
    if (s.can) {
        const CanStats& c = s.can_stats;
        std::snprintf(b, sizeof b,
                      "CAN: %" PRIu64 " messages in %" PRIu64 " segments (%" PRIu64 " segmented), %" PRIu64
                      " other frames; segment errors %" PRIu64 " (out of order %" PRIu64 ", without start %" PRIu64
                      ", lost last segment %" PRIu64 ", too long %" PRIu64 ", no slot %" PRIu64 ", empty %" PRIu64
                      "), messages lost %" PRIu64 ", unfinished at the end %" PRIu64 ", identity mismatch %" PRIu64 "\n",
                      c.messages, c.segments, c.multi_segment_messages, c.not_vdc_frames, c.segment_errors, c.out_of_order,
                      c.without_start, c.lost_last_segment, c.too_long, c.no_slot, c.empty_frames, c.messages_lost,
                      c.unfinished_at_end, c.identity_mismatch);
        o += b;
    }
    std::snprintf(b, sizeof b,
                  "master: %" PRIu64 " A requests, %" PRIu64 " B, %" PRIu64 " D frames; duplicate %" PRIu64
                  ", out of order %" PRIu64 ", CRC errors %" PRIu64 ", decode errors %" PRIu64 ", missing B %" PRIu64
                  ", missing D %" PRIu64 "\n",
                  s.master.a_requests, s.master.b_frames, s.master.d_frames, s.master.duplicate, s.master.out_of_order,
                  s.master.crc_errors, s.master.decode_errors, s.master.missing_b, s.master.missing_d);
    o += b;
    std::snprintf(b, sizeof b, "%-7s %9s %9s %6s %6s %6s %6s %6s %6s %6s  %s\n", "module", "A replies", "C replies",
                  "lostA", "lostC", "late", "dup", "ooo", "crc", "decode", "A reply latency");
    o += b;
    for (const auto& [a, m] : s.modules) {
        std::snprintf(b, sizeof b, "%-7u %9" PRIu64 " %9" PRIu64 " %6" PRIu64 " %6" PRIu64 " %6" PRIu64 " %6" PRIu64
                      " %6" PRIu64 " %6" PRIu64 " %6" PRIu64 "  %s\n",
                      a, m.a_replies, m.c_replies, m.lost_a, m.lost_c, m.late, m.duplicate, m.out_of_order, m.crc_errors,
                      m.decode_errors, pct_text(m.a_latency_us).c_str());
        o += b;
        o += "        C reply latency: " + pct_text(m.c_latency_us) + "\n";
        if (s.can && (m.identity_mismatch || m.segment_errors || m.messages_lost)) {
            std::snprintf(b, sizeof b,
                          "        CAN: identity mismatch %" PRIu64 ", segment errors %" PRIu64 ", messages lost in segments %" PRIu64 "\n",
                          m.identity_mismatch, m.segment_errors, m.messages_lost);
            o += b;
        }
    }
    o += "\n" + histogram("communication time histogram:", s.comm_us);
    for (const auto& [a, m] : s.modules) {
        o += histogram(("module " + std::to_string(a) + " A reply latency histogram:").c_str(), m.a_latency_us);
    }
    return o;
}

}  // namespace vdc::dump
