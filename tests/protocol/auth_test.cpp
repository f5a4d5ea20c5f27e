// The keyed tag (protocol/auth.hpp) on every message type: added to what the encoders
// produce, checked by the receiver before anything of the payload is used. A changed byte
// anywhere in header or payload (with the CRC made right again, as a forger would), another
// key or another sender's identity fails the check; the typed decoders still decode the
// tagged message.
#include <gtest/gtest.h>

#include <array>
#include <vector>

#include "vdcbus/protocol/auth.hpp"
#include "vdcbus/protocol/crc32c.hpp"
#include "vdcbus/protocol/cyclic.hpp"
#include "vdcbus/protocol/management.hpp"

using namespace vdc::proto;

namespace {

const std::array<std::uint8_t, 6> kMaster{0x02, 0x76, 0x64, 0x63, 0x00, 0xfe};

AuthKey key(std::uint8_t id, std::uint8_t fill) {
    AuthKey k;
    k.id = id;
    k.bytes.fill(fill);
    return k;
}

// Restore the CRC after an edit: what a forger who knows the algorithm but not the key does.
void fix_crc(std::vector<std::uint8_t>& m) {
    const std::size_t n = m.size() - 4;
    const std::uint32_t c = crc32c(std::span(m).first(n));
    for (int i = 0; i < 4; ++i) m[n + static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(c >> (24 - 8 * i));
}

std::vector<std::uint8_t> tagged_d(const AuthKey& k) {
    std::array<std::uint8_t, 256> b{};
    const std::array<vdc::CommD, 2> d{vdc::CommD{1.5}, vdc::CommD{-0.25}};
    const Encoded e = encode_d(b, ProtocolConfig{}, {77, 0x4242, 2, {}}, 1, d);
    EXPECT_TRUE(e.ok());
    const Encoded t = add_auth_tag(b, e.length, k, kMaster);
    EXPECT_TRUE(t.ok()) << to_string(t.error);
    EXPECT_EQ(t.length, e.length + kAuthTagBytes);
    return {b.begin(), b.begin() + static_cast<std::ptrdiff_t>(t.length)};
}

}  // namespace

TEST(AuthTag, TaggedMessageChecksAndStillDecodes) {
    const AuthKey k = key(3, 0x5c);
    const auto m = tagged_d(k);
    const auto v = decode_message(m);
    ASSERT_TRUE(v.ok());
    EXPECT_EQ(key_id_of(v.value.header), 3);
    EXPECT_EQ(v.value.tag.size(), kAuthTagBytes);
    EXPECT_EQ(check_auth_tag(v.value, m, k, kMaster), AuthCheck::ok);
    const auto d = decode_d_for(v.value, ProtocolConfig{}, 2);
    ASSERT_TRUE(d.ok()) << to_string(d.error);
    EXPECT_NEAR(d.value.value.projection_torque, -0.25, 1e-3);
}

// Every byte of header and payload is covered: flip each in turn (CRC fixed) and the check fails.
TEST(AuthTag, EveryHeaderAndPayloadByteIsCovered) {
    const AuthKey k = key(0, 0x11);
    const auto m = tagged_d(k);
    const auto v0 = decode_message(m);
    ASSERT_TRUE(v0.ok());
    const std::size_t body = kHeaderBytes + v0.value.header.payload_length;
    for (std::size_t i = 0; i < body + kAuthTagBytes; ++i) {
        auto x = m;
        x[i] ^= 0x01;
        fix_crc(x);
        const auto v = decode_message(x);
        if (!v.ok()) continue;  // a header the codec itself refuses (version, type, lengths)
        EXPECT_NE(check_auth_tag(v.value, x, k, kMaster), AuthCheck::ok) << "byte " << i << " not covered";
    }
}

TEST(AuthTag, AnotherKeyOrSenderFails) {
    const AuthKey k = key(1, 0x22);
    const auto m = tagged_d(k);
    const auto v = decode_message(m);
    ASSERT_TRUE(v.ok());
    EXPECT_EQ(check_auth_tag(v.value, m, key(1, 0x23), kMaster), AuthCheck::bad_tag);
    EXPECT_EQ(check_auth_tag(v.value, m, key(2, 0x22), kMaster), AuthCheck::wrong_key_id);
    const std::array<std::uint8_t, 6> module_mac{0x02, 0x76, 0x64, 0x63, 0x00, 0x01};
    EXPECT_EQ(check_auth_tag(v.value, m, k, module_mac), AuthCheck::bad_tag);
}

// What cannot be tagged is refused, not half-done: a message that already has a tag, a key id
// above 7, a buffer with no room for the tag, bytes that are not a message.
TEST(AuthTag, RefusesWhatCannotBeTagged) {
    const AuthKey k = key(0, 0x33);
    auto m = tagged_d(k);
    EXPECT_EQ(add_auth_tag(m, m.size(), k, kMaster).error, Error::bad_tag);
    std::array<std::uint8_t, 64> b{};
    const Encoded e = encode_state_command(b, {1, 2, 1, {}}, Profile::compact16, kBroadcast, StateCommandCode::stop);
    ASSERT_TRUE(e.ok());
    const std::array<std::uint8_t, 64> before = b;
    EXPECT_EQ(add_auth_tag(b, e.length, key(8, 0), kMaster).error, Error::bad_tag);
    EXPECT_EQ(add_auth_tag(std::span(b).first(e.length + 3), e.length, k, kMaster).error, Error::buffer_too_small);
    EXPECT_EQ(b, before) << "a refused tag changed the message";
    b[0] = 9;
    EXPECT_EQ(add_auth_tag(b, e.length, k, kMaster).error, Error::bad_version);
}

// The memo a host's nodes share: the same bytes, key and sender give the kept verdict without
// computing the tag again; any difference (a byte, the key, the sender) computes it afresh.
TEST(AuthTag, TheMemoReusesAVerdictOnlyForTheSameBytesKeyAndSender) {
    const AuthKey k = key(1, 0x11), other = key(1, 0x12);
    std::vector<std::uint8_t> d = tagged_d(k);
    const auto check = [](TagMemo& memo, const std::vector<std::uint8_t>& msg, const AuthKey& key_,
                          std::span<const std::uint8_t> sender) {
        const auto v = decode_message(msg);
        EXPECT_TRUE(v.ok());
        return memo.check(v.value, msg, key_, sender);
    };
    TagMemo memo;
    EXPECT_EQ(check(memo, d, k, kMaster), AuthCheck::ok);
    EXPECT_EQ(memo.reused(), 0u);
    for (int i = 0; i < 11; ++i) EXPECT_EQ(check(memo, d, k, kMaster), AuthCheck::ok);  // 12 nodes, one tag
    EXPECT_EQ(memo.reused(), 11u);
    EXPECT_EQ(check(memo, d, other, kMaster), AuthCheck::bad_tag);
    const std::array<std::uint8_t, 6> rogue{0x02, 0, 0, 0, 0x0e, 0x0e};
    EXPECT_EQ(check(memo, d, k, kMaster), AuthCheck::ok);
    EXPECT_EQ(check(memo, d, k, rogue), AuthCheck::bad_tag);
    EXPECT_EQ(check(memo, d, k, kMaster), AuthCheck::ok);
    std::vector<std::uint8_t> altered = d;
    altered[20] ^= 0x01;  // a payload byte, the CRC made right
    fix_crc(altered);
    EXPECT_EQ(check(memo, altered, k, kMaster), AuthCheck::bad_tag);
    EXPECT_EQ(check(memo, altered, k, kMaster), AuthCheck::bad_tag);  // kept: still bad
    EXPECT_EQ(check(memo, d, k, kMaster), AuthCheck::ok);
    EXPECT_EQ(memo.reused(), 12u);
}
