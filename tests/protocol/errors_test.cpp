// Every decode error reason, each produced by the smallest change to a valid message.
#include <gtest/gtest.h>

#include <array>
#include <limits>
#include <vector>

#include "vdcbus/protocol/crc32c.hpp"
#include "vdcbus/protocol/cyclic.hpp"
#include "vdcbus/protocol/ethernet.hpp"
#include "vdcbus/protocol/management.hpp"
#include "vdcbus/protocol/quantize.hpp"

using namespace vdc;
using namespace vdc::proto;

namespace {

const ProtocolConfig kCfg{};

std::vector<std::uint8_t> b_message(std::size_t n = 3, std::span<const std::uint8_t> tag = {}) {
    std::vector<CommB> v(n);
    std::vector<std::uint8_t> buf(1500);
    MessageContext ctx{42, 7, 2, tag};
    const Encoded e = encode_b(buf, kCfg, ctx, 1, v);
    EXPECT_TRUE(e.ok());
    buf.resize(e.length);
    return buf;
}

// Recompute the CRC after editing header or payload, so the intended check is the one hit.
void reseal(std::vector<std::uint8_t>& m) {
    const std::size_t body = m.size() - 4;
    const std::uint32_t c = crc32c(std::span(m).first(body));
    for (int i = 0; i < 4; ++i) m[body + i] = std::uint8_t(c >> (24 - 8 * i));
}

}  // namespace

TEST(DecodeErrors, ShortBuffer) {
    const auto m = b_message();
    EXPECT_EQ(decode_message(std::span(m).first(15)).error, Error::short_buffer);        // no full header
    EXPECT_EQ(decode_message(std::span(m).first(m.size() - 1)).error, Error::short_buffer);  // CRC cut
    EXPECT_EQ(decode_b_for(std::span(m).first(0), kCfg, 1).error, Error::short_buffer);
}

TEST(DecodeErrors, BadVersion) {
    auto m = b_message();
    m[0] = 2;
    reseal(m);
    EXPECT_EQ(decode_b_for(m, kCfg, 1).error, Error::bad_version);
}

TEST(DecodeErrors, UnknownType) {
    auto m = b_message();
    m[1] = 0x42;
    reseal(m);
    EXPECT_EQ(decode_message(m).error, Error::unknown_type);
}

TEST(DecodeErrors, BadProfile) {
    auto m = b_message();
    m[14] = 7;  // not a profile at all
    reseal(m);
    EXPECT_EQ(decode_message(m).error, Error::bad_profile);
    ProtocolConfig full;
    full.profile = Profile::full32;
    EXPECT_EQ(decode_b_for(b_message(), full, 1).error, Error::bad_profile);  // valid frame, other profile
}

TEST(DecodeErrors, BadTag) {
    auto m = b_message();
    m[2] |= kFlagAuthTag;  // flag without a tag length
    reseal(m);
    EXPECT_EQ(decode_message(m).error, Error::bad_tag);
}

TEST(DecodeErrors, AuthTagCarriedAndChecked) {
    const std::array<std::uint8_t, 8> tag{1, 2, 3, 4, 5, 6, 7, 8};
    const auto m = b_message(2, tag);
    const auto v = decode_message(m);
    ASSERT_TRUE(v.ok());
    ASSERT_EQ(v.value.tag.size(), 8u);
    EXPECT_EQ(v.value.tag[7], 8);
    EXPECT_TRUE(decode_b_for(m, kCfg, 2).ok());  // the tag does not move the payload
    auto bad = m;
    bad[bad.size() - 5] ^= 1;  // last tag byte: covered by the CRC
    EXPECT_EQ(decode_message(bad).error, Error::bad_crc);
}

TEST(DecodeErrors, BadLength) {
    auto m = b_message(3);
    // Claim 4 modules with the payload of 3: lengths disagree.
    m[17] = 4;
    reseal(m);
    EXPECT_EQ(decode_b_for(m, kCfg, 1).error, Error::bad_length);
    // A reply with a payload one byte short.
    std::array<std::uint8_t, 64> buf{};
    const Encoded e = encode_a_reply(buf, kCfg, {}, 1, 0, CommA{});
    std::vector<std::uint8_t> a(buf.begin(), buf.begin() + e.length);
    a[13] -= 1;
    a.erase(a.begin() + 20);
    reseal(a);
    EXPECT_EQ(decode_a_reply(a, kCfg).error, Error::bad_length);
}

TEST(DecodeErrors, BadCrc) {
    auto m = b_message();
    m[30] ^= 0x10;  // a flipped payload bit
    EXPECT_EQ(decode_b_for(m, kCfg, 1).error, Error::bad_crc);
    auto h = b_message();
    h[5] ^= 0x01;  // a flipped cycle bit
    EXPECT_EQ(decode_message(h).error, Error::bad_crc);
}

TEST(DecodeErrors, WrongType) {
    const auto m = b_message();
    EXPECT_EQ(decode_d_for(m, kCfg, 1).error, Error::wrong_type);
    EXPECT_EQ(decode_a_reply(m, kCfg).error, Error::wrong_type);
    EXPECT_EQ(decode_configure(m).error, Error::wrong_type);
}

TEST(DecodeErrors, BadModuleCount) {
    auto m = b_message(1);
    m[17] = 0;  // count 0
    reseal(m);
    EXPECT_EQ(decode_b_for(m, kCfg, 1).error, Error::bad_module_count);
    auto f = b_message(1);
    f[16] = 0;  // first 0
    reseal(f);
    EXPECT_EQ(decode_b_for(f, kCfg, 1).error, Error::bad_module_count);
    std::array<std::uint8_t, 64> buf{};
    EXPECT_EQ(encode_a_request(buf, kCfg, {}, 250, 10).error, Error::bad_module_count);  // past 254
}

TEST(DecodeErrors, BadAddress) {
    auto m = b_message(3);
    m[16 + 2 + 34] = 9;  // second package says module 9
    reseal(m);
    EXPECT_EQ(decode_b_for(m, kCfg, 2).error, Error::bad_address);
    EXPECT_TRUE(decode_b_for(m, kCfg, 1).ok());
    std::array<BPackage, 3> all{};
    EXPECT_EQ(decode_b_all(m, kCfg, all).error, Error::bad_address);
    // A reply whose package address differs from the header address.
    std::array<std::uint8_t, 64> buf{};
    const Encoded e = encode_a_reply(buf, kCfg, {}, 5, 0, CommA{});
    std::vector<std::uint8_t> a(buf.begin(), buf.begin() + e.length);
    a[3] = 6;
    reseal(a);
    EXPECT_EQ(decode_a_reply(a, kCfg).error, Error::bad_address);
    EXPECT_EQ(encode_a_reply(buf, kCfg, {}, kBroadcast, 0, CommA{}).error, Error::bad_address);
}

TEST(DecodeErrors, NotAddressed) {
    const auto m = b_message(3);
    EXPECT_EQ(decode_b_for(m, kCfg, 4).error, Error::not_addressed);
    EXPECT_EQ(decode_b_for(m, kCfg, 0).error, Error::not_addressed);
}

TEST(DecodeErrors, BadField) {
    std::array<std::uint8_t, 64> buf{};
    const Encoded e = encode_state_command(buf, {}, Profile::compact16, 1, StateCommandCode::stop);
    std::vector<std::uint8_t> m(buf.begin(), buf.begin() + e.length);
    m[16] = 9;
    reseal(m);
    EXPECT_EQ(decode_state_command(m).error, Error::bad_field);
}

TEST(DecodeErrors, BadEthertype) {
    std::array<std::uint8_t, 60> f{};
    ASSERT_TRUE(finish_eth_frame(f, {{}, {}, 0x0800}, 20).ok());
    EXPECT_EQ(parse_eth_header(f, 0x88B5).error, Error::bad_ethertype);
    EXPECT_EQ(parse_eth_header(std::span(f).first(13), 0x88B5).error, Error::short_buffer);
}

TEST(EncodeErrors, BufferTooSmallAndBadConfig) {
    std::array<std::uint8_t, 20> small{};
    std::array<CommB, 1> v{};
    EXPECT_EQ(encode_b(small, kCfg, {}, 1, v).error, Error::buffer_too_small);
    ProtocolConfig bad;
    bad.scales.force = 0.0;
    std::array<std::uint8_t, 64> buf{};
    EXPECT_EQ(encode_c_reply(buf, bad, {}, 1, 0, CommC{}).error, Error::bad_config);
}

TEST(Ethernet, HeaderAndPadding) {
    std::array<std::uint8_t, 64> f;
    f.fill(0xEE);
    const EthHeader h{{0x03, 0x56, 0x44, 0x43, 0x00, 0x01}, {0x02, 0, 0, 0, 0, 1}, 0x88B5};
    const Encoded e = finish_eth_frame(f, h, 22);
    ASSERT_TRUE(e.ok());
    EXPECT_EQ(e.length, 60u);  // 14 + 46: the minimum frame without FCS
    EXPECT_EQ(f[12], 0x88);
    EXPECT_EQ(f[13], 0xB5);
    EXPECT_EQ(f[59], 0x00);  // padding zeroed
    EXPECT_EQ(f[60], 0xEE);  // nothing written past the frame
    const auto p = parse_eth_header(f, 0x88B5);
    ASSERT_TRUE(p.ok());
    EXPECT_EQ(p.value.dst, h.dst);
    EXPECT_EQ(p.value.src, h.src);
    EXPECT_TRUE(is_multicast(ProtocolConfig{}.group_mac));
    EXPECT_TRUE(is_locally_administered(ProtocolConfig{}.group_mac));
}

TEST(Config, InvalidScaleIsNamed) {
    WireScales s;
    EXPECT_EQ(invalid_scale(s), nullptr);
    s.moment = -2.0;
    ASSERT_NE(invalid_scale(s), nullptr);
    EXPECT_STREQ(invalid_scale(s), "moment");
    s.moment = 1.0;
    s.gravity = std::numeric_limits<double>::infinity();
    EXPECT_STREQ(invalid_scale(s), "gravity");
}
