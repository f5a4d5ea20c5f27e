// Golden vectors: the hex examples in docs/protocol.md §10 are read from the document itself;
// each must equal what the encoder produces for the documented values and must decode back to
// those values (within half a quantization step), so doc and code cannot drift.
#include <gtest/gtest.h>

#include <fstream>
#include <functional>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "vdcbus/protocol/auth.hpp"
#include "vdcbus/protocol/can.hpp"
#include "vdcbus/protocol/cyclic.hpp"
#include "vdcbus/protocol/ethernet.hpp"
#include "vdcbus/protocol/management.hpp"
#include "vdcbus/protocol/quantize.hpp"

using namespace vdc;
using namespace vdc::proto;
using Bytes = std::vector<std::uint8_t>;

namespace {

// Fenced blocks "```hex golden=NAME" (hex bytes, whitespace free) and "```can golden=NAME"
// (one cansend-style frame per line: ID#DATA classic, ID##<flags>DATA FD).
struct Doc {
    std::map<std::string, Bytes> hex;
    std::map<std::string, std::vector<CanFrame>> can;
};

Bytes parse_hex(const std::string& s) {
    Bytes out;
    std::string digits;
    for (char c : s)
        if (std::isxdigit(static_cast<unsigned char>(c))) digits += c;
    EXPECT_EQ(digits.size() % 2, 0u) << "odd number of hex digits";
    for (std::size_t i = 0; i + 1 < digits.size(); i += 2) out.push_back(std::uint8_t(std::stoul(digits.substr(i, 2), nullptr, 16)));
    return out;
}

const Doc& doc() {
    static const Doc d = [] {
        Doc r;
        std::ifstream f(std::string(VDCBUS_SOURCE_DIR) + "/docs/protocol.md");
        EXPECT_TRUE(f) << "cannot open docs/protocol.md";
        std::string line, kind, name, body;
        bool in = false;
        while (std::getline(f, line)) {
            if (!in && (line.rfind("```hex golden=", 0) == 0 || line.rfind("```can golden=", 0) == 0)) {
                kind = line.substr(3, 3);
                name = line.substr(line.find('=') + 1);
                body.clear();
                in = true;
            } else if (in && line.rfind("```", 0) == 0) {
                in = false;
                if (kind == "hex") {
                    r.hex[name] = parse_hex(body);
                } else {
                    std::istringstream ls(body);
                    std::string fl;
                    while (std::getline(ls, fl)) {
                        if (fl.empty()) continue;
                        CanFrame fr;
                        const auto h = fl.find('#');
                        fr.id = std::uint32_t(std::stoul(fl.substr(0, h), nullptr, 16));
                        std::string data = fl.substr(h + 1);
                        if (!data.empty() && data[0] == '#') {
                            fr.flags = std::uint8_t(kCanFlagFd | (std::stoul(data.substr(1, 1), nullptr, 16) & 1 ? kCanFlagBrs : 0));
                            data = data.substr(2);
                        }
                        const Bytes b = parse_hex(data);
                        fr.len = std::uint8_t(b.size());
                        std::copy(b.begin(), b.end(), fr.data.begin());
                        r.can[name].push_back(fr);
                    }
                }
            } else if (in) {
                body += line + "\n";
            }
        }
        return r;
    }();
    return d;
}

std::string to_hex(const Bytes& b) {
    std::ostringstream o;
    for (std::size_t i = 0; i < b.size(); ++i) {
        char t[4];
        std::snprintf(t, sizeof t, "%02x", b[i]);
        o << t << ((i % 16 == 15 || i + 1 == b.size()) ? "\n" : " ");
    }
    return o.str();
}

std::string to_cansend(const std::vector<CanFrame>& fs) {
    std::ostringstream o;
    for (const auto& f : fs) {
        char t[8];
        std::snprintf(t, sizeof t, "%03X#", f.id);
        o << t;
        if (f.flags & kCanFlagFd) o << '#' << ((f.flags & kCanFlagBrs) ? '1' : '0');
        for (int i = 0; i < f.len; ++i) {
            std::snprintf(t, sizeof t, "%02X", f.data[i]);
            o << t;
        }
        o << "\n";
    }
    return o.str();
}

// The documented example values (docs/protocol.md §10).
const MessageContext kMaster{1000, 0x1234, 0x0002};
const MessageContext kModule{1000, 0x1234, 0x0002};

std::array<CommB, 2> b_values() {
    std::array<CommB, 2> b{};
    b[0].required_joint_velocity = 0.5;
    b[0].gravity_up = Vec3(0, 0, 9.81);
    b[1].velocity << 0.1, 0, 0, 0, 0, 0.5;
    b[1].required_velocity << 0.1, 0, 0, 0, 0, 0.6;
    b[1].required_joint_velocity = 0.6;
    b[1].gravity_up = Vec3(0, 9.81, 0);
    return b;
}
CommB b_full_value() {
    CommB b = b_values()[1];
    b.required_acceleration << 0, 0, 0, 0, 0, 1.5;
    b.required_joint_acceleration = 1.5;
    b.has_required_acceleration = true;
    return b;
}
const CommC kC{(Vec6() << 0, 0, 49.05, 0.5, -1.25, 0).finished()};
const std::array<CommD, 2> kD{CommD{2.5}, CommD{-0.75}};
const std::uint8_t kTag[8] = {0xA1, 0xA2, 0xA3, 0xA4, 0xA5, 0xA6, 0xA7, 0xA8};
const char kDescriptorChunk[] = "name: elbow\n";
const MacAddress kMasterMac{0x02, 0x00, 0x00, 0x00, 0x00, 0x01};
// §10's key: id 1, bytes 00 01 … 1f.
AuthKey doc_key() {
    AuthKey k;
    k.id = 1;
    for (std::size_t i = 0; i < k.bytes.size(); ++i) k.bytes[i] = static_cast<std::uint8_t>(i);
    return k;
}

ProtocolConfig cfg(Profile p) {
    ProtocolConfig c;
    c.profile = p;
    return c;
}

DiscoveryReply discovery_value() {
    DiscoveryReply v;
    v.name = fixed_text<32>("elbow");
    v.serial = fixed_text<16>("SN0001");
    v.firmware_major = 1;
    v.firmware_minor = 2;
    v.firmware_patch = 3;
    v.descriptor_length = 1234;
    for (std::size_t i = 0; i < 32; ++i) v.descriptor_hash[i] = std::uint8_t(i);
    v.profiles = kProfileCompact16Bit | kProfileFull32Bit;
    v.state = ModuleState::unconfigured;
    return v;
}

Bytes run(const std::function<Encoded(std::span<std::uint8_t>)>& enc) {
    Bytes b(1514);
    const Encoded e = enc(b);
    EXPECT_TRUE(e.ok()) << to_string(e.error);
    b.resize(e.length);
    return b;
}

Bytes d_message() { return run([](auto o) { return encode_d(o, cfg(Profile::compact16), kMaster, 1, std::span(kD).first(1)); }); }

std::map<std::string, Bytes> encoded() {
    const auto c16 = cfg(Profile::compact16);
    const auto f32 = cfg(Profile::full32);
    std::map<std::string, Bytes> m;
    m["a_request"] = run([&](auto o) { return encode_a_request(o, c16, kMaster, 1, 2); });
    m["a_request_auth"] = run([&](auto o) {
        const Encoded e = encode_a_request(o, c16, kMaster, 1, 2);
        return add_auth_tag(o, e.length, doc_key(), kMasterMac);
    });
    // Session keys (§3.7): the master's nonce A0…AF, module 2's B0…BF.
    {
        Nonce nm{}, nk{};
        for (std::size_t i = 0; i < kNonceBytes; ++i) {
            nm[i] = static_cast<std::uint8_t>(0xA0 + i);
            nk[i] = static_cast<std::uint8_t>(0xB0 + i);
        }
        const MacAddress module_mac{0x02, 0x00, 0x00, 0x00, 0x00, 0x02};
        m["configure_auth"] = run([&](auto o) {
            Configure c;
            c.address = 2;
            c.session = 0x1234;
            const Encoded e = encode_configure(o, {1, 0, 1}, Profile::compact16, kUnconfigured, c);
            return add_auth_tag(o, e.length, doc_key(), kMasterMac, &nm);
        });
        m["configure_accept_auth"] = run([&](auto o) {
            const StatusReport s{ModuleState::configured, ReportReason::configure_reply, ReportResult::accepted, 0, 0};
            const Encoded e = encode_status_report(o, {1, 0x1234, 1}, Profile::compact16, 2, s);
            return add_auth_tag(o, e.length, doc_key(), module_mac, &nk);
        });
        const AuthKey g = derive_group_key(doc_key(), 0x1234, nm);
        const AuthKey mk = derive_module_key(doc_key(), 0x1234, nm, nk);
        m["session_group_key"] = Bytes(g.bytes.begin(), g.bytes.end());
        m["session_module_key"] = Bytes(mk.bytes.begin(), mk.bytes.end());
        m["a_request_session"] = run([&](auto o) {
            const Encoded e = encode_a_request(o, c16, kMaster, 1, 2);
            return add_auth_tag(o, e.length, g, kMasterMac);
        });
    }
    m["a_reply_compact16"] = run([&](auto o) { return encode_a_reply(o, c16, kModule, 2, kPkgEnabled, CommA{1.0, false, 0}); });
    m["b_compact16"] = run([&](auto o) { const auto b = b_values(); return encode_b(o, c16, kMaster, 1, b); });
    m["c_reply_compact16"] = run([&](auto o) { return encode_c_reply(o, c16, kModule, 1, kPkgEnabled, kC); });
    m["d_compact16"] = run([&](auto o) { return encode_d(o, c16, kMaster, 1, kD); });
    m["a_reply_full32"] = run([&](auto o) { return encode_a_reply(o, f32, kModule, 2, kPkgEnabled, CommA{1.0, true, -0.25}); });
    m["b_full32"] = run([&](auto o) { const std::array<CommB, 1> b{b_full_value()}; return encode_b(o, f32, kMaster, 2, b); });
    m["discovery_request"] = run([&](auto o) { return encode_discovery_request(o, {0, 0, 1}, Profile::compact16); });
    m["discovery_reply"] = run([&](auto o) { return encode_discovery_reply(o, {0, 0, 0}, Profile::compact16, kUnconfigured, discovery_value()); });
    m["descriptor_read_request"] = run([&](auto o) { return encode_descriptor_read_request(o, {0, 0, 1}, Profile::compact16, 2, {0, 512}); });
    m["descriptor_read_reply"] = run([&](auto o) {
        return encode_descriptor_read_reply(o, {0, 0, 1}, Profile::compact16, 2,
            {0, 1234, {reinterpret_cast<const std::uint8_t*>(kDescriptorChunk), sizeof kDescriptorChunk - 1}});
    });
    m["configure"] = run([&](auto o) { Configure c; c.address = 2; c.session = 0x1234; return encode_configure(o, {0, 0, 1}, Profile::compact16, kUnconfigured, c); });
    m["state_command_tagged"] = run([&](auto o) {
        return encode_state_command(o, {1000, 0x1234, 2, std::span(kTag)}, Profile::compact16, kBroadcast, StateCommandCode::stop);
    });
    m["status_report"] = run([&](auto o) {
        StatusReport s{ModuleState::fault, ReportReason::fault_raised, ReportResult::accepted, fault::over_temperature, 3};
        return encode_status_report(o, {1000, 0x1234, 4 | kStatusFault}, Profile::compact16, 2, s);
    });
    m["diagnostics_reply"] = run([&](auto o) {
        DiagnosticsReply d;
        d.state = ModuleState::enabled;
        d.flags = kDiagOwned;
        d.session = 0x1234;
        d.saturation_count = 3;
        d.owner = kMasterMac;
        d.watchdog_periods = 50;
        d.counters[diag::frames] = 4000;
        d.counters[diag::a_replies] = 1000;
        d.counters[diag::torques_applied] = 999;
        return encode_diagnostics_reply(o, {0x00C0FFEE, 0x1234, 2}, Profile::compact16, 2, d);
    });
    {
        Bytes f(1514);
        const Encoded e = encode_a_request(std::span(f).subspan(kEthHeaderBytes), c16, kMaster, 1, 2);
        const Encoded fe = finish_eth_frame(f, {ProtocolConfig{}.group_mac, kMasterMac, 0x88B5}, e.length);
        EXPECT_TRUE(fe.ok());
        f.resize(fe.length);
        m["eth_a_request"] = f;
    }
    return m;
}

std::vector<CanFrame> can_frames(CanMode mode) {
    const Bytes d = d_message();
    std::vector<CanFrame> f(kMaxSegments);
    const Encoded e = can_segment(d, can_id_for_message(d).value, mode, f);
    EXPECT_TRUE(e.ok());
    f.resize(e.length);
    return f;
}

double half(double s, std::int32_t code = kMaxCode16) { return quantization_step(s, code) / 2 * (1 + 1e-9); }

}  // namespace

TEST(Golden, DocumentBytesEqualEncoderOutput) {
    const auto enc = encoded();
    for (const auto& [name, bytes] : enc) {
        const auto it = doc().hex.find(name);
        if (it == doc().hex.end()) {
            ADD_FAILURE() << "docs/protocol.md lacks\n```hex golden=" << name << "\n" << to_hex(bytes) << "```";
            continue;
        }
        EXPECT_EQ(it->second, bytes) << name << ": the encoder now produces\n" << to_hex(bytes);
    }
    EXPECT_EQ(doc().hex.size(), enc.size()) << "the document has vectors the test does not check";
    for (auto [name, mode] : {std::pair{"can_fd_d", CanMode::fd}, std::pair{"can_classic_d", CanMode::classic}}) {
        const auto fr = can_frames(mode);
        const auto it = doc().can.find(name);
        if (it == doc().can.end()) {
            ADD_FAILURE() << "docs/protocol.md lacks\n```can golden=" << name << "\n" << to_cansend(fr) << "```";
            continue;
        }
        ASSERT_EQ(it->second.size(), fr.size()) << to_cansend(fr);
        for (std::size_t i = 0; i < fr.size(); ++i) {
            EXPECT_EQ(it->second[i].id, fr[i].id);
            EXPECT_EQ(it->second[i].flags, fr[i].flags);
            ASSERT_EQ(it->second[i].len, fr[i].len) << to_cansend(fr);
            EXPECT_TRUE(std::equal(fr[i].data.begin(), fr[i].data.begin() + fr[i].len, it->second[i].data.begin()))
                << name << " frame " << i << ": the encoder now produces\n" << to_cansend(fr);
        }
    }
}

TEST(Golden, DocumentBytesDecodeAsTheDocumentSays) {
    const auto& h = doc().hex;
    const auto c16 = cfg(Profile::compact16);
    const auto f32 = cfg(Profile::full32);
    const WireScales s;
    ASSERT_EQ(h.count("b_compact16"), 1u);

    const auto ar = decode_a_request(h.at("a_request"), c16);
    ASSERT_TRUE(ar.ok());
    EXPECT_EQ(ar.value.header.cycle, 1000u);
    EXPECT_EQ(ar.value.header.session, 0x1234);
    EXPECT_EQ(ar.value.count, 2);

    const auto a = decode_a_reply(h.at("a_reply_compact16"), c16);
    ASSERT_TRUE(a.ok());
    EXPECT_EQ(a.value.address, 2);
    EXPECT_NEAR(a.value.value.joint_position, 1.0, half(s.position, kMaxCode24));

    const auto bv = b_values();
    for (std::uint8_t k = 1; k <= 2; ++k) {
        const auto b = decode_b_for(h.at("b_compact16"), c16, k);
        ASSERT_TRUE(b.ok());
        EXPECT_NEAR(b.value.value.required_joint_velocity, bv[k - 1].required_joint_velocity, half(s.joint_velocity));
        for (int i = 0; i < 3; ++i) EXPECT_NEAR(b.value.value.gravity_up[i], bv[k - 1].gravity_up[i], half(s.gravity));
        EXPECT_NEAR(b.value.value.velocity[0], bv[k - 1].velocity[0], half(s.linear_velocity));
        EXPECT_NEAR(b.value.value.required_velocity[5], bv[k - 1].required_velocity[5], half(s.angular_velocity));
    }
    const auto c = decode_c_reply(h.at("c_reply_compact16"), c16);
    ASSERT_TRUE(c.ok());
    EXPECT_NEAR(c.value.value.required_net_force[2], 49.05, half(s.force));
    EXPECT_NEAR(c.value.value.required_net_force[4], -1.25, half(s.moment));
    const auto d = decode_d_for(h.at("d_compact16"), c16, 2);
    ASSERT_TRUE(d.ok());
    EXPECT_NEAR(d.value.value.projection_torque, -0.75, half(s.torque));

    const auto af = decode_a_reply(h.at("a_reply_full32"), f32);
    ASSERT_TRUE(af.ok());
    EXPECT_EQ(af.value.value.joint_position, 1.0);     // exact in float32
    EXPECT_EQ(af.value.value.joint_velocity, -0.25);
    const auto bf = decode_b_for(h.at("b_full32"), f32, 2);
    ASSERT_TRUE(bf.ok());
    EXPECT_EQ(bf.value.value.required_joint_acceleration, 1.5);
    EXPECT_NEAR(bf.value.value.required_velocity[5], 0.6, 0.6 * std::ldexp(1.0, -24));

    const auto dr = decode_discovery_reply(h.at("discovery_reply"));
    ASSERT_TRUE(dr.ok());
    EXPECT_EQ(std::string(dr.value.body.name.data(), fixed_text_length(dr.value.body.name)), "elbow");
    EXPECT_EQ(dr.value.body.descriptor_length, 1234u);
    const auto rr = decode_descriptor_read_reply(h.at("descriptor_read_reply"));
    ASSERT_TRUE(rr.ok());
    EXPECT_EQ(std::string(rr.value.body.chunk.begin(), rr.value.body.chunk.end()), kDescriptorChunk);
    const auto cf = decode_configure(h.at("configure"));
    ASSERT_TRUE(cf.ok());
    EXPECT_EQ(cf.value.body.address, 2);
    EXPECT_EQ(cf.value.body.scales.position, WireScales{}.position);
    const auto sc = decode_state_command(h.at("state_command_tagged"));
    ASSERT_TRUE(sc.ok());
    EXPECT_EQ(sc.value.body, StateCommandCode::stop);
    const auto sv = decode_message(h.at("state_command_tagged"));
    ASSERT_EQ(sv.value.tag.size(), 8u);
    EXPECT_EQ(sv.value.tag[0], 0xA1);
    const auto st = decode_status_report(h.at("status_report"));
    ASSERT_TRUE(st.ok());
    EXPECT_EQ(st.value.body.fault_bits, fault::over_temperature);
    const auto dg = decode_diagnostics_reply(h.at("diagnostics_reply"));
    ASSERT_TRUE(dg.ok());
    EXPECT_EQ(dg.value.header.cycle, 0x00C0FFEEu);  // the request's token, echoed
    EXPECT_EQ(dg.value.body.state, ModuleState::enabled);
    EXPECT_EQ(dg.value.body.owner, kMasterMac);
    EXPECT_EQ(dg.value.body.counters[diag::frames], 4000u);
    EXPECT_EQ(dg.value.body.counters[diag::hardware_faults], 0u);

    const Bytes& eth = h.at("eth_a_request");
    const auto eh = parse_eth_header(eth, 0x88B5);
    ASSERT_TRUE(eh.ok());
    EXPECT_EQ(eh.value.src, kMasterMac);
    EXPECT_TRUE(decode_a_request(eth_payload(eth), c16).ok());

    for (const char* name : {"can_fd_d", "can_classic_d"}) {
        CanReassembler r;
        CanReassembler::Result res;
        for (const auto& f : doc().can.at(name)) res = r.push(f);
        ASSERT_EQ(res.status, CanReassembler::Status::complete) << name;
        const auto dd = decode_d_for(res.message, c16, 1);
        ASSERT_TRUE(dd.ok()) << name << ": " << to_string(dd.error);
        EXPECT_NEAR(dd.value.value.projection_torque, 2.5, half(s.torque));
    }
}

// The baselines' joint torque in D (encode_d_joint_torque) is the documented D message byte for
// byte: docs/protocol.md §4.3 says so, and a module in torque mode reads τ_k from it.
TEST(Golden, JointTorqueDIsTheDocumentedD) {
    const auto c16 = cfg(Profile::compact16);
    const std::array<JointTorqueCommand, 2> tau{JointTorqueCommand{2.5}, JointTorqueCommand{-0.75}};
    const Bytes m = run([&](auto o) { return encode_d_joint_torque(o, c16, kMaster, 1, tau); });
    EXPECT_EQ(m, doc().hex.at("d_compact16")) << to_hex(m);
    const auto t = decode_d_joint_torque_for(doc().hex.at("d_compact16"), c16, 1);
    ASSERT_TRUE(t.ok());
    EXPECT_NEAR(t.value.value.joint_torque, 2.5, half(c16.scales.torque));
}

// The tagged A_REQUEST of §10 checks with its key and its sender, and with nothing else.
TEST(Golden, DocumentedTagChecksOnlyWithItsKeyAndSender) {
    const Bytes& b = doc().hex.at("a_request_auth");
    const auto m = decode_message(b);
    ASSERT_TRUE(m.ok());
    EXPECT_EQ(key_id_of(m.value.header), 1);
    EXPECT_EQ(check_auth_tag(m.value, b, doc_key(), kMasterMac), AuthCheck::ok);
    AuthKey other = doc_key();
    other.bytes[31] ^= 1;
    EXPECT_EQ(check_auth_tag(m.value, b, other, kMasterMac), AuthCheck::bad_tag);
    const MacAddress rogue{0x02, 0x00, 0x00, 0x00, 0x0e, 0x0e};
    EXPECT_EQ(check_auth_tag(m.value, b, doc_key(), rogue), AuthCheck::bad_tag);
    other = doc_key();
    other.id = 2;
    EXPECT_EQ(check_auth_tag(m.value, b, other, kMasterMac), AuthCheck::wrong_key_id);
    const auto plain = decode_message(doc().hex.at("a_request"));
    ASSERT_TRUE(plain.ok());
    EXPECT_EQ(check_auth_tag(plain.value, doc().hex.at("a_request"), doc_key(), kMasterMac), AuthCheck::no_tag);
    const auto opaque = decode_message(doc().hex.at("state_command_tagged"));  // 8 opaque bytes
    ASSERT_TRUE(opaque.ok());
    EXPECT_EQ(check_auth_tag(opaque.value, doc().hex.at("state_command_tagged"), AuthKey{}, kMasterMac),
              AuthCheck::wrong_length);
}
