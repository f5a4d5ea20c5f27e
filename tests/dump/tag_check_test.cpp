// vdc-dump's tag checker (tools/vdc_dump/src/tag_check.hpp) fed frames the protocol library
// encoded and tagged as the master and the modules tag them: a whole session checks; an
// altered frame (CRC re-sealed), a frame relayed with another source MAC, an earlier session's
// frame replayed and every frame under another key do not; a session whose CONFIGURE is not
// in the capture has no key; without a key tags are described, unchecked.
#include <gtest/gtest.h>

#include "auth_scenario.hpp"
#include "frame.hpp"
#include "tag_check.hpp"
#include "vdcbus/protocol/can.hpp"

using namespace vdc::dumptest;
using vdc::dump::DecodedFrame;
using vdc::dump::TagChecker;
using vdc::dump::TagVerdict;
namespace proto = vdc::proto;

namespace {

constexpr std::uint16_t kS1 = 0x0101, kS2 = 0x0202;

DecodedFrame decoded(const Frame& f) {
    return vdc::dump::decode_frame(f.bytes, f.bytes.size(), f.ts_ns, proto::ProtocolConfig{}.ethertype,
                                   proto::WireScales{});
}

std::vector<DecodedFrame> check_all(TagChecker& c, const std::vector<Frame>& frames) {
    std::vector<DecodedFrame> out;
    for (const Frame& f : frames) {
        out.push_back(decoded(f));
        c.check(out.back());
    }
    return out;
}

// Three modules, discovery, configuration, enable and four cycles.
AuthBus one_session() {
    AuthBus bus(test_bus_key());
    bus.session(kS1, test_nonce(1), 10, 3, 100, 4);
    return bus;
}

std::size_t index_of(const std::vector<Frame>& v, proto::MsgType t, std::uint8_t address, std::size_t from = 0) {
    for (std::size_t i = from; i < v.size(); ++i)
        if (v[i].type == t && v[i].address == address) return i;
    throw std::runtime_error("no such frame");
}

TEST(TagCheck, AWholeSessionChecksOk) {
    const AuthBus bus = one_session();
    TagChecker c(test_bus_key());
    const auto out = check_all(c, bus.frames);
    // 1 + 3 discovery, 3 × (CONFIGURE, acceptance, ENABLE, reply), 4 cycles × (3 + 3 × 2) frames.
    ASSERT_EQ(out.size(), 4u + 12u + 36u);
    int nonces = 0;
    for (std::size_t i = 0; i < out.size(); ++i) {
        const DecodedFrame& f = out[i];
        ASSERT_TRUE(f.crc_ok) << i;
        EXPECT_TRUE(f.tag.tagged) << i;
        EXPECT_EQ(f.tag.key_id, 1) << i;
        EXPECT_EQ(f.tag.verdict, TagVerdict::ok) << i << " " << vdc::dump::type_name(f.header.type) << ": " << f.tag.why;
        EXPECT_EQ(f.tag.tag.size(), proto::kAuthTagBytes);
        nonces += f.tag.has_nonce;
    }
    EXPECT_EQ(nonces, 6);  // 3 CONFIGUREs and 3 acceptances
    EXPECT_EQ(out[index_of(bus.frames, proto::MsgType::b, proto::kBroadcast)].tag.role, proto::KeyRole::group);
    EXPECT_EQ(out[index_of(bus.frames, proto::MsgType::a_reply, 2)].tag.role, proto::KeyRole::module);
    EXPECT_EQ(out[index_of(bus.frames, proto::MsgType::configure, 0)].tag.role, proto::KeyRole::bus);
    EXPECT_EQ(out[index_of(bus.frames, proto::MsgType::configure, 0)].tag.nonce, test_nonce(1));
    EXPECT_EQ(c.counts().tagged, out.size());
    EXPECT_EQ(c.counts().ok, out.size());
    EXPECT_EQ(c.counts().bad + c.counts().no_key + c.counts().untagged + c.counts().unchecked, 0u);
}

TEST(TagCheck, APayloadByteFlippedWithTheCrcResealedIsBad) {
    AuthBus bus = one_session();
    // One frame of each key: a module's A reply, the master's B, a discovery reply.
    const std::size_t reply = index_of(bus.frames, proto::MsgType::a_reply, 2);
    const std::size_t b = index_of(bus.frames, proto::MsgType::b, proto::kBroadcast);
    const std::size_t disc = index_of(bus.frames, proto::MsgType::discovery_reply, 0);
    for (std::size_t i : {reply, b, disc}) {
        bus.frames[i].bytes[kEthHeaderBytes + proto::kHeaderBytes + 3] ^= 0x01;
        reseal_crc(bus.frames[i]);
    }
    TagChecker c(test_bus_key());
    const auto out = check_all(c, bus.frames);
    for (std::size_t i : {reply, b, disc}) {
        EXPECT_TRUE(out[i].crc_ok) << i;
        EXPECT_EQ(out[i].tag.verdict, TagVerdict::bad) << i;
        EXPECT_EQ(out[i].tag.why, "bad tag") << i;
    }
    EXPECT_EQ(c.counts().bad, 3u);
    EXPECT_EQ(c.counts().ok, out.size() - 3);
}

TEST(TagCheck, AFrameRelayedWithAnotherSourceMacIsBad) {
    AuthBus bus = one_session();
    const proto::MacAddress rogue{0x02, 0, 0, 0, 9, 9}, m2 = module_mac(2);
    const std::size_t c3 = index_of(bus.frames, proto::MsgType::c_reply, 3);
    const std::size_t a1 = index_of(bus.frames, proto::MsgType::a_reply, 1);
    const std::size_t d = index_of(bus.frames, proto::MsgType::d, proto::kBroadcast);
    const std::size_t enable = index_of(bus.frames, proto::MsgType::state_command, 1);
    auto relay = [&](std::size_t i, const proto::MacAddress& src) {
        std::copy(src.begin(), src.end(), bus.frames[i].bytes.begin() + 6);
    };
    relay(c3, rogue);     // module 3's C reply from a station that accepted no CONFIGURE
    relay(a1, m2);        // module 1's A reply as module 2's
    relay(d, rogue);      // the master's D
    relay(enable, rogue);  // the master's ENABLE to module 1
    TagChecker c(test_bus_key());
    const auto out = check_all(c, bus.frames);
    for (std::size_t i : {c3, a1, d, enable}) {
        EXPECT_EQ(out[i].tag.verdict, TagVerdict::bad) << i << " " << vdc::dump::type_name(out[i].header.type);
        EXPECT_EQ(out[i].tag.why.rfind("bad tag", 0), 0u) << out[i].tag.why;
    }
    EXPECT_NE(out[c3].tag.why.find("another station than module 3"), std::string::npos) << out[c3].tag.why;
    EXPECT_NE(out[d].tag.why.find("its sender opened no session"), std::string::npos) << out[d].tag.why;
    EXPECT_EQ(c.counts().bad, 4u);
    EXPECT_EQ(c.counts().ok, out.size() - 4);
}

TEST(TagCheck, ASessionWhoseConfigureIsNotCapturedHasNoKey) {
    AuthBus bus(test_bus_key());
    bus.session(kS1, test_nonce(1), 10, 2, 100, 2);
    std::vector<Frame> cut;
    for (const Frame& f : bus.frames)
        if (f.type != proto::MsgType::configure) cut.push_back(f);
    TagChecker c(test_bus_key());
    const auto out = check_all(c, cut);
    for (std::size_t i = 0; i < out.size(); ++i) {
        const DecodedFrame& f = out[i];
        if (f.tag.role == proto::KeyRole::bus) {
            EXPECT_EQ(f.tag.verdict, TagVerdict::ok) << i;  // discovery and the acceptances
        } else {
            EXPECT_EQ(f.tag.verdict, TagVerdict::no_key) << i;
            EXPECT_EQ(f.tag.why, "no CONFIGURE of session 0x0101 in the capture");
        }
    }
    EXPECT_EQ(c.counts().no_key, 4u + 2u * 7u);  // 2 ENABLEs, 2 replies, 2 cycles × 7
    EXPECT_EQ(c.counts().ok, 3u + 2u);
}

TEST(TagCheck, AFrameOfSessionOneReplayedAfterSessionTwoStartedIsBad) {
    AuthBus bus(test_bus_key());
    bus.session(kS1, test_nonce(1), 10, 2, 100, 2);
    const std::vector<Frame> first = bus.frames;
    bus.session(kS2, test_nonce(2), 20, 2, 1, 2, false);
    const std::size_t n_ok = bus.frames.size();
    for (proto::MsgType t : {proto::MsgType::a_request, proto::MsgType::b, proto::MsgType::d})
        bus.frames.push_back(first[index_of(first, t, proto::kBroadcast)]);
    for (proto::MsgType t : {proto::MsgType::a_reply, proto::MsgType::c_reply, proto::MsgType::state_command})
        bus.frames.push_back(first[index_of(first, t, 2)]);
    TagChecker c(test_bus_key());
    const auto out = check_all(c, bus.frames);
    for (std::size_t i = 0; i < n_ok; ++i) EXPECT_EQ(out[i].tag.verdict, TagVerdict::ok) << i << ": " << out[i].tag.why;
    for (std::size_t i = n_ok; i < out.size(); ++i) {
        EXPECT_EQ(out[i].header.session, kS1);
        EXPECT_EQ(out[i].tag.verdict, TagVerdict::bad) << i << " " << vdc::dump::type_name(out[i].header.type);
        EXPECT_NE(out[i].tag.why.find("session 0x0101 is over"), std::string::npos) << out[i].tag.why;
    }
    EXPECT_EQ(c.counts().bad, 6u);
}

TEST(TagCheck, UnderAnotherKeyEveryFrameIsBad) {
    const AuthBus bus = one_session();
    TagChecker other(test_bus_key(1, 0x99));
    const auto out = check_all(other, bus.frames);
    for (std::size_t i = 0; i < out.size(); ++i) EXPECT_EQ(out[i].tag.verdict, TagVerdict::bad) << i;
    EXPECT_EQ(other.counts().bad, out.size());
    TagChecker other_id(test_bus_key(2));
    check_all(other_id, bus.frames);
    EXPECT_EQ(other_id.counts().bad, out.size());
}

TEST(TagCheck, WithoutAKeyTagsAreUncheckedAndWithOneUntaggedFramesSaySo) {
    AuthBus bus = one_session();
    TagChecker none;
    const auto out = check_all(none, bus.frames);
    for (const DecodedFrame& f : out) {
        EXPECT_EQ(f.tag.verdict, TagVerdict::unchecked);
        EXPECT_EQ(f.tag.key_id, 1);
    }
    EXPECT_EQ(none.counts().unchecked, out.size());
    // An untagged A reply of module 1 in the session.
    const proto::MessageContext ctx{103, kS1, 2, {}};
    bus.send_raw(module_mac(1), master_mac(), proto::MsgType::a_reply,
                 proto::encode_a_reply(bus.buffer(), bus.config(), ctx, 1, proto::kPkgEnabled, vdc::CommA{}).length);
    TagChecker with(test_bus_key());
    const auto all = check_all(with, bus.frames);
    EXPECT_FALSE(all.back().tag.tagged);
    EXPECT_EQ(all.back().tag.verdict, TagVerdict::untagged);
    EXPECT_EQ(with.counts().untagged, 1u);
    TagChecker none2;
    EXPECT_EQ(check_all(none2, bus.frames).back().tag.verdict, TagVerdict::none);
}

// On CAN a station is one byte (the node, or 0x80 for the master) and the identifier says who
// sent: the same session checks, and a reply on another module's identifier does not.
TEST(TagCheck, OnCanTheStationByteIsTheIdentity) {
    using namespace proto;
    const AuthKey bus = test_bus_key();
    const Nonce nm = test_nonce(5), nk = test_nonce(6);
    const std::uint8_t master[1] = {vdc::dump::kCanMasterStation}, node2[1] = {2};
    std::vector<std::uint8_t> buf(512);
    TagChecker c(bus);
    auto feed = [&](Encoded e, std::uint32_t id, const AuthKey& key, std::span<const std::uint8_t> who,
                    const Nonce* n) {
        EXPECT_TRUE(e.ok());
        const Encoded t = add_auth_tag(buf, e.length, key, who, n);
        EXPECT_TRUE(t.ok());
        DecodedFrame f;
        f.link = vdc::dump::Link::can;
        f.can.id = id;
        vdc::dump::decode_vdc_message(f, std::span<const std::uint8_t>(buf).first(t.length), WireScales{});
        c.check(f);
        return f.tag;
    };
    Configure cf;
    cf.address = 2;
    cf.session = kS1;
    // The CONFIGURE goes to node 2 on the master's management identifier.
    EXPECT_EQ(feed(encode_configure(buf, {1, 0, 1, {}}, Profile::compact16, 2, cf), can_id(CanFunction::mgmt_request, 2),
                   bus, master, &nm)
                  .verdict,
              TagVerdict::ok);
    StatusReport r;
    r.reason = ReportReason::configure_reply;
    EXPECT_EQ(feed(encode_status_report(buf, {1, kS1, 1, {}}, Profile::compact16, 2, r),
                   can_id(CanFunction::status_report, 2), bus, node2, &nk)
                  .verdict,
              TagVerdict::ok);
    const AuthKey mk = derive_module_key(bus, kS1, nm, nk), gk = derive_group_key(bus, kS1, nm);
    const ProtocolConfig cfg;
    const MessageContext ctx{7, kS1, 2, {}};
    EXPECT_EQ(feed(encode_a_request(buf, cfg, ctx, 2, 1), can_id(CanFunction::a_request, kCanNodeAll), gk, master, nullptr)
                  .verdict,
              TagVerdict::ok);
    EXPECT_EQ(feed(encode_a_reply(buf, cfg, ctx, 2, kPkgEnabled, vdc::CommA{}), can_id(CanFunction::a_reply, 2), mk, node2,
                   nullptr)
                  .verdict,
              TagVerdict::ok);
    EXPECT_EQ(feed(encode_state_command(buf, {2, kS1, 1, {}}, Profile::compact16, 2, StateCommandCode::enable),
                   can_id(CanFunction::state_command, 2), mk, master, nullptr)
                  .verdict,
              TagVerdict::ok);
    // Module 2's reply, tagged as node 2 sends it, but on node 3's identifier.
    const auto relayed = feed(encode_a_reply(buf, cfg, ctx, 2, kPkgEnabled, vdc::CommA{}), can_id(CanFunction::a_reply, 3),
                              mk, node2, nullptr);
    EXPECT_EQ(relayed.verdict, TagVerdict::bad);
    EXPECT_EQ(c.counts().ok, 5u);
    EXPECT_EQ(c.counts().bad, 1u);
}

}  // namespace
