// vdc-rogue's pure parts (tools/vdc_rogue/src): every frame it builds decodes with the protocol
// codec as what it claims to be, so a receiver refuses it for the reason the attack is about;
// what it learns from a master's frame; the attack list.
#include <gtest/gtest.h>

#include <random>
#include <vector>

#include "attacks.hpp"
#include "bus_view.hpp"
#include "frames.hpp"
#include "vdcbus/protocol/auth.hpp"
#include "vdcbus/protocol/cyclic.hpp"
#include "vdcbus/protocol/message.hpp"

namespace {
using namespace vdc;
using rogue::Stamp;
using rogue::Tagging;

const proto::MacAddress kMaster{0x02, 0, 0, 0, 0, 0x01};
const proto::MacAddress kModule{0x02, 0, 0, 0, 0, 0x22};
const proto::MacAddress kRogue{0x02, 0, 0, 0, 0, 0x66};

std::span<const std::uint8_t> message_of(const std::vector<std::uint8_t>& f, std::size_t len) {
    return proto::eth_payload(std::span<const std::uint8_t>(f.data(), len));
}

TEST(RogueFrames, SpoofedDIsTheMastersDForTheCycleWithTheTorqueAndNoTag) {
    std::vector<std::uint8_t> f(1600);
    const proto::ProtocolConfig cfg;
    proto::AuthKey unused;
    const std::size_t len = rogue::d_frame(f, cfg, kMaster, Stamp{4711, 99, proto::Profile::compact16}, 1, 3, 90.0,
                                           Tagging::none, unused);
    ASSERT_GT(len, 0u);
    const auto eth = proto::parse_eth_header(std::span<const std::uint8_t>(f.data(), len), cfg.ethertype);
    ASSERT_TRUE(eth.ok());
    EXPECT_EQ(eth.value.dst, cfg.group_mac);
    EXPECT_EQ(eth.value.src, kMaster);
    const auto m = proto::decode_message(message_of(f, len));
    ASSERT_TRUE(m.ok());
    EXPECT_EQ(m.value.header.type, proto::MsgType::d);
    EXPECT_EQ(m.value.header.cycle, 4711u);
    EXPECT_EQ(m.value.header.session, 99u);
    EXPECT_TRUE(m.value.tag.empty());
    for (std::uint8_t k = 1; k <= 3; ++k) {
        const auto d = proto::decode_d_for(m.value, cfg, k);
        ASSERT_TRUE(d.ok()) << int(k);
        EXPECT_NEAR(d.value.value.projection_torque, 90.0, cfg.scales.torque / 32767.0);
    }
}

TEST(RogueFrames, WrongKeyTagHasTheBusKeysIdAndFailsTheBusKeysCheck) {
    std::mt19937_64 rng(3);
    const proto::AuthKey bus = rogue::random_key(1, rng);
    const proto::AuthKey wrong = rogue::random_key(1, rng);
    std::vector<std::uint8_t> f(1600);
    const proto::ProtocolConfig cfg;
    const std::size_t len =
        rogue::d_frame(f, cfg, kMaster, Stamp{5, 7, proto::Profile::full32}, 1, 2, -50.0, Tagging::wrong_key, wrong);
    ASSERT_GT(len, 0u);
    const auto msg = message_of(f, len);
    const auto m = proto::decode_message(msg);
    ASSERT_TRUE(m.ok());
    EXPECT_EQ(proto::key_id_of(m.value.header), 1);
    EXPECT_EQ(proto::check_auth_tag(m.value, msg, bus, kMaster), proto::AuthCheck::bad_tag);
    EXPECT_EQ(proto::check_auth_tag(m.value, msg, wrong, kMaster), proto::AuthCheck::ok);  // a real tag, of another key
    EXPECT_EQ(proto::check_auth_tag(m.value, msg, wrong, kRogue), proto::AuthCheck::bad_tag);
}

TEST(RogueFrames, ForgedAReplyIsTheModulesReplyToTheMaster) {
    std::vector<std::uint8_t> f(1600);
    const proto::ProtocolConfig cfg;
    proto::AuthKey unused;
    const std::size_t len =
        rogue::a_reply_frame(f, cfg, kMaster, kModule, Stamp{12, 34, proto::Profile::compact16}, 2, 1.0, Tagging::none, unused);
    ASSERT_GT(len, 0u);
    const auto eth = proto::parse_eth_header(std::span<const std::uint8_t>(f.data(), len), cfg.ethertype);
    EXPECT_EQ(eth.value.dst, kMaster);
    EXPECT_EQ(eth.value.src, kModule);
    const auto a = proto::decode_a_reply(message_of(f, len), cfg);
    ASSERT_TRUE(a.ok());
    EXPECT_EQ(a.value.address, 2);
    EXPECT_EQ(a.value.header.cycle, 12u);
    EXPECT_EQ(a.value.header.session, 34u);
    EXPECT_NEAR(a.value.value.joint_position, 1.0, cfg.scales.position / 8388607.0);
}

TEST(RogueFrames, BadCrcFrameFailsOnlyItsCrc) {
    std::vector<std::uint8_t> f(1600);
    const proto::ProtocolConfig cfg;
    const std::size_t len = rogue::bad_crc_frame(f, cfg, cfg.group_mac, kRogue, Stamp{1, 2, proto::Profile::compact16}, 3);
    ASSERT_GT(len, 0u);
    EXPECT_EQ(proto::decode_message(message_of(f, len)).error, proto::Error::bad_crc);
    f[proto::kEthHeaderBytes + proto::message_length(2 + 3 * 4) - 1] ^= 0x01;  // the flipped bit back
    EXPECT_TRUE(proto::decode_message(message_of(f, len)).ok());
}

TEST(RogueFrames, GarbageAndReplayedFrames) {
    std::mt19937_64 rng(1);
    std::vector<std::uint8_t> f(1600);
    const proto::ProtocolConfig cfg;
    const std::size_t len = rogue::garbage_frame(f, cfg.group_mac, kRogue, cfg.ethertype, 10, rng);
    EXPECT_EQ(len, proto::kEthHeaderBytes + proto::kEthMinPayload);  // raised to the minimum
    EXPECT_TRUE(proto::parse_eth_header(std::span<const std::uint8_t>(f.data(), len), cfg.ethertype).ok());

    std::vector<std::uint8_t> d(1600), out(1600);
    proto::AuthKey unused;
    const std::size_t dl =
        rogue::d_frame(d, cfg, kRogue, Stamp{9, 9, proto::Profile::compact16}, 1, 1, 1.0, Tagging::none, unused);
    d.resize(dl);
    ASSERT_EQ(rogue::replayed_frame(out, d, &kMaster), dl);
    EXPECT_TRUE(std::equal(out.begin() + 6, out.begin() + 12, kMaster.begin()));
    EXPECT_TRUE(std::equal(out.begin() + 12, out.begin() + dl, d.begin() + 12));  // the message untouched
    ASSERT_EQ(rogue::replayed_frame(out, d, nullptr), dl);
    EXPECT_TRUE(std::equal(out.begin(), out.begin() + dl, d.begin()));
}

TEST(RogueBusView, LearnsTheMasterSessionCycleAndModulesFromAnARequest) {
    const proto::ProtocolConfig cfg;
    std::vector<std::uint8_t> f(200);
    std::mt19937_64 rng(2);
    const proto::AuthKey key = rogue::random_key(5, rng);
    const auto e = proto::encode_a_request(std::span<std::uint8_t>(f).subspan(14), cfg, {777, 4242, 2, {}}, 1, 3);
    ASSERT_TRUE(e.ok());
    const auto t = proto::add_auth_tag(std::span<std::uint8_t>(f).subspan(14), e.length, key, kMaster);
    ASSERT_TRUE(t.ok());
    const auto fl = proto::finish_eth_frame(f, {cfg.group_mac, kMaster, cfg.ethertype}, t.length);
    ASSERT_TRUE(fl.ok());
    rogue::BusView v(cfg);
    EXPECT_FALSE(v.cycling());
    const auto o = v.observe(std::span<const std::uint8_t>(f.data(), fl.length));
    EXPECT_TRUE(o.vdc && o.from_master);
    EXPECT_TRUE(v.cycling());
    EXPECT_EQ(*v.master_mac(), kMaster);
    EXPECT_EQ(v.session(), 4242);
    EXPECT_EQ(v.cycle(), 777u);
    EXPECT_EQ(v.module_count(), 3);
    EXPECT_TRUE(v.tagged());
    EXPECT_EQ(v.key_id(), 5);
    // A corrupted frame teaches nothing.
    f[20] ^= 0xFF;
    rogue::BusView w(cfg);
    EXPECT_FALSE(w.observe(std::span<const std::uint8_t>(f.data(), fl.length)).vdc);
    EXPECT_FALSE(w.cycling());
}

TEST(RogueAttacks, ListParsing) {
    using rogue::Attack;
    const auto all = rogue::parse_attack_list("all", false);
    EXPECT_EQ(all.size(), rogue::kAttackCount - 1);
    EXPECT_EQ(rogue::parse_attack_list("all", true).size(), rogue::kAttackCount);
    EXPECT_TRUE(rogue::parse_attack_list("none", false).empty());
    EXPECT_EQ(rogue::parse_attack_list("spoof_d,garbage,spoof_d", false),
              (std::vector<Attack>{Attack::spoof_d, Attack::garbage}));
    EXPECT_THROW(rogue::parse_attack_list("spoof", false), std::invalid_argument);
    EXPECT_THROW(rogue::parse_attack_list("previous_session", false), std::invalid_argument);
}

}  // namespace
