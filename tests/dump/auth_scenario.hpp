// Tagged traffic for the tag-check tests, as vdc-master and vdc-moduled send it with the bus key
// (docs/protocol.md §3.6-3.7): discovery and CONFIGURE under the bus key (CONFIGURE with the
// master's nonce), each module's acceptance under the bus key with its own nonce, then ENABLE and
// its reply under the module's key, and cycles with A_REQUEST, B, D under the group key and A and
// C replies under the module's key. Encoded by the protocol library, tagged with
// proto::add_auth_tag and the keys proto::derive_* give, as Ethernet frames.
#pragma once
#include <cstdint>
#include <fstream>
#include <stdexcept>
#include <string>
#include <sys/stat.h>
#include <vector>

#include "scenario.hpp"
#include "vdcbus/protocol/auth.hpp"
#include "vdcbus/protocol/crc32c.hpp"
#include "vdcbus/protocol/management.hpp"

namespace vdc::dumptest {

using proto::kEthHeaderBytes;
using proto::kEthMaxFrame;
using proto::kEthMaxPayload;

inline proto::AuthKey test_bus_key(std::uint8_t id = 1, std::uint8_t seed = 0x40) {
    proto::AuthKey k;
    k.id = id;
    for (std::size_t i = 0; i < k.bytes.size(); ++i) k.bytes[i] = static_cast<std::uint8_t>(seed + 7 * i);
    return k;
}

inline proto::Nonce test_nonce(std::uint8_t seed) {
    proto::Nonce n{};
    for (std::size_t i = 0; i < n.size(); ++i) n[i] = static_cast<std::uint8_t>(seed * 13 + i);
    return n;
}

// The key file vdc-master reads (robot/key_file.hpp), mode 0600.
inline void write_key_file(const std::string& path, const proto::AuthKey& k) {
    std::ofstream f(path);
    f << "key_id: " << int(k.id) << "\nkey: ";
    for (auto b : k.bytes) {
        char c[3];
        std::snprintf(c, sizeof c, "%02x", b);
        f << c;
    }
    f << "\n";
    f.close();
    ::chmod(path.c_str(), 0600);
}

inline proto::MacAddress master_mac() { return {0x02, 0, 0, 0, 0, 0x01}; }
inline proto::MacAddress module_mac(std::uint8_t a) { return {0x02, 0, 0, 0, 1, a}; }

// Re-seal the CRC after a test changed bytes of an encoded Ethernet frame.
inline void reseal_crc(Frame& f) {
    const std::size_t msg = kEthHeaderBytes;
    const std::size_t payload = (std::size_t{f.bytes[msg + 12]} << 8) | f.bytes[msg + 13];
    const std::size_t body = proto::kHeaderBytes + payload + f.bytes[msg + 15];
    const std::uint32_t crc = proto::crc32c(std::span<const std::uint8_t>(f.bytes).subspan(msg, body));
    for (int i = 0; i < 4; ++i) f.bytes[msg + body + i] = static_cast<std::uint8_t>(crc >> (24 - 8 * i));
}

class AuthBus {
public:
    explicit AuthBus(const proto::AuthKey& bus) : bus_(bus) {}
    std::vector<Frame> frames;
    std::int64_t t = kT0;

    // One session of `modules` modules with `cycles` cycles from `first_cycle`: discovery (when
    // `discover`), CONFIGURE and acceptance, ENABLE and its reply, then the cycles.
    void session(std::uint16_t session, const proto::Nonce& master_nonce, std::uint8_t module_seed, int modules,
                 std::uint32_t first_cycle, int cycles, bool discover = true) {
        using namespace proto;
        const AuthKey group = derive_group_key(bus_, session, master_nonce);
        std::vector<AuthKey> mk(static_cast<std::size_t>(modules) + 1);
        const MacAddress m = master_mac();
        if (discover) {
            send(m, cfg_.group_mac, MsgType::discovery_request, encode_discovery_request(buf_, {seq_++, 0, 1, {}}, cfg_.profile),
                 bus_, nullptr);
            for (std::uint8_t a = 1; a <= modules; ++a) {
                DiscoveryReply r;
                r.name = fixed_text<32>("joint");
                send(module_mac(a), m, MsgType::discovery_reply,
                     encode_discovery_reply(buf_, {0, 0, 0, {}}, cfg_.profile, 0, r), bus_, nullptr);
            }
        }
        for (std::uint8_t a = 1; a <= modules; ++a) {
            Configure c;
            c.address = a;
            c.session = session;
            send(m, module_mac(a), MsgType::configure, encode_configure(buf_, {seq_++, 0, 1, {}}, cfg_.profile, 0, c),
                 bus_, &master_nonce);
            const Nonce mine = test_nonce(static_cast<std::uint8_t>(module_seed + a));
            mk[a] = derive_module_key(bus_, session, master_nonce, mine);
            StatusReport r;
            r.state = ModuleState::configured;
            r.reason = ReportReason::configure_reply;
            send(module_mac(a), m, MsgType::status_report,
                 encode_status_report(buf_, {seq_++, session, 1, {}}, cfg_.profile, a, r), bus_, &mine);
        }
        for (std::uint8_t a = 1; a <= modules; ++a) {
            send(m, module_mac(a), MsgType::state_command,
                 encode_state_command(buf_, {seq_++, session, 1, {}}, cfg_.profile, a, StateCommandCode::enable), mk[a],
                 nullptr);
            StatusReport r;
            r.state = ModuleState::enabled;
            r.reason = ReportReason::state_command_reply;
            send(module_mac(a), m, MsgType::status_report,
                 encode_status_report(buf_, {seq_++, session, 2, {}}, cfg_.profile, a, r), mk[a], nullptr);
        }
        for (int k = 0; k < cycles; ++k) {
            const std::uint32_t c = first_cycle + static_cast<std::uint32_t>(k);
            const MessageContext ctx{c, session, 2, {}};
            send(m, cfg_.group_mac, MsgType::a_request,
                 encode_a_request(buf_, cfg_, ctx, 1, static_cast<std::uint8_t>(modules)), group, nullptr);
            for (std::uint8_t a = 1; a <= modules; ++a) {
                CommA v;
                v.joint_position = 0.1 * a;
                send(module_mac(a), m, MsgType::a_reply, encode_a_reply(buf_, cfg_, ctx, a, kPkgEnabled, v), mk[a],
                     nullptr);
            }
            std::vector<CommB> b(static_cast<std::size_t>(modules));
            send(m, cfg_.group_mac, MsgType::b, encode_b(buf_, cfg_, ctx, 1, b), group, nullptr);
            for (std::uint8_t a = 1; a <= modules; ++a)
                send(module_mac(a), m, MsgType::c_reply, encode_c_reply(buf_, cfg_, ctx, a, kPkgEnabled, CommC{}),
                     mk[a], nullptr);
            std::vector<CommD> d(static_cast<std::size_t>(modules));
            send(m, cfg_.group_mac, MsgType::d, encode_d(buf_, cfg_, ctx, 1, d), group, nullptr);
        }
    }

    // One encoded message, tagged with `key` as sent by `src` (its MAC is the identity), framed.
    void send(const proto::MacAddress& src, const proto::MacAddress& dst, proto::MsgType type, const proto::Encoded& e,
              const proto::AuthKey& key, const proto::Nonce* nonce) {
        if (!e.ok()) throw std::runtime_error("encode failed");
        const proto::Encoded tagged = proto::add_auth_tag(buf_, e.length, key, src, nonce);
        if (!tagged.ok()) throw std::runtime_error("add_auth_tag failed");
        send_raw(src, dst, type, tagged.length);
    }
    // The message in the buffer as it is (untagged).
    void send_raw(const proto::MacAddress& src, const proto::MacAddress& dst, proto::MsgType type, std::size_t length) {
        Frame f;
        f.ts_ns = (t += 10'000);
        f.type = type;
        f.address = buf_[3];
        f.cycle = static_cast<std::uint32_t>(buf_[4]) << 24 | static_cast<std::uint32_t>(buf_[5]) << 16 |
                  static_cast<std::uint32_t>(buf_[6]) << 8 | buf_[7];
        f.bytes.assign(kEthMaxFrame, 0);
        std::copy(buf_.begin(), buf_.begin() + static_cast<long>(length), f.bytes.begin() + kEthHeaderBytes);
        const proto::Encoded fin = proto::finish_eth_frame(f.bytes, proto::EthHeader{dst, src, cfg_.ethertype}, length);
        if (!fin.ok()) throw std::runtime_error("frame failed");
        f.bytes.resize(fin.length);
        frames.push_back(std::move(f));
    }
    std::vector<std::uint8_t>& buffer() { return buf_; }
    const proto::ProtocolConfig& config() const { return cfg_; }

private:
    proto::AuthKey bus_;
    proto::ProtocolConfig cfg_;
    std::vector<std::uint8_t> buf_ = std::vector<std::uint8_t>(kEthMaxPayload);
    std::uint32_t seq_ = 1;  // management sequence (one counter for the test: each side only moves forward)
};

}  // namespace vdc::dumptest
