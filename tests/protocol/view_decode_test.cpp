// The MessageView decoders (one CRC per frame), max_packages_per_message for a transport's own
// limit, and the baselines' joint-torque encoding of D.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstring>
#include <limits>
#include <vector>

#include "vdcbus/protocol/can.hpp"
#include "vdcbus/protocol/crc32c.hpp"
#include "vdcbus/protocol/cyclic.hpp"
#include "vdcbus/protocol/management.hpp"
#include "vdcbus/protocol/quantize.hpp"

using namespace vdc;
using namespace vdc::proto;
using Bytes = std::vector<std::uint8_t>;

namespace {

ProtocolConfig config(Profile p) {
    ProtocolConfig c;
    c.profile = p;
    return c;
}

Bytes take(const Bytes& buf, const Encoded& e) {
    EXPECT_TRUE(e.ok()) << to_string(e.error);
    return Bytes(buf.begin(), buf.begin() + static_cast<std::ptrdiff_t>(e.length));
}

const MessageContext kCtx{1000, 0x1234, 2, {}};

std::array<CommB, 3> b_values() {
    std::array<CommB, 3> b{};
    for (std::size_t j = 0; j < b.size(); ++j) {
        b[j].velocity[0] = 0.1 * double(j + 1);
        b[j].required_velocity[5] = -0.2 * double(j + 1);
        b[j].required_joint_velocity = 0.5;
        b[j].gravity_up[2] = 9.81;
        b[j].has_required_acceleration = true;
        b[j].required_acceleration[3] = 1.5;
        b[j].required_joint_acceleration = -0.75;
    }
    return b;
}

}  // namespace

// The view form gives exactly what the byte form gives, for every typed decoder.
TEST(ViewDecode, SameResultAsByteForm) {
    for (const Profile p : {Profile::compact16, Profile::full32}) {
        const ProtocolConfig cfg = config(p);
        Bytes buf(1500);
        const auto b = b_values();
        const std::array<CommD, 3> d{CommD{2.5}, CommD{-0.75}, CommD{10.0}};

        const Bytes areq = take(buf, encode_a_request(buf, cfg, kCtx, 1, 3));
        const auto va = decode_message(areq);
        ASSERT_TRUE(va.ok());
        const auto ar_b = decode_a_request(areq, cfg);
        const auto ar_v = decode_a_request(va.value, cfg);
        ASSERT_TRUE(ar_v.ok());
        EXPECT_EQ(ar_v.value.first, ar_b.value.first);
        EXPECT_EQ(ar_v.value.count, 3);
        EXPECT_EQ(ar_v.value.header.cycle, 1000u);

        const Bytes arep = take(buf, encode_a_reply(buf, cfg, kCtx, 2, kPkgEnabled, CommA{1.0, true, -0.25}));
        const auto vr = decode_message(arep);
        ASSERT_TRUE(vr.ok());
        const auto a_v = decode_a_reply(vr.value, cfg);
        ASSERT_TRUE(a_v.ok());
        EXPECT_EQ(a_v.value.value.joint_position, decode_a_reply(arep, cfg).value.value.joint_position);
        EXPECT_EQ(a_v.value.address, 2);

        const Bytes bm = take(buf, encode_b(buf, cfg, kCtx, 1, b));
        const auto vb = decode_message(bm);
        ASSERT_TRUE(vb.ok());
        for (std::uint8_t k = 1; k <= 3; ++k) {
            const auto x = decode_b_for(vb.value, cfg, k);
            const auto y = decode_b_for(bm, cfg, k);
            ASSERT_TRUE(x.ok() && y.ok());
            EXPECT_EQ(x.value.value.velocity, y.value.value.velocity);
            EXPECT_EQ(x.value.value.required_velocity, y.value.value.required_velocity);
            EXPECT_EQ(x.value.value.required_acceleration, y.value.value.required_acceleration);
        }
        EXPECT_EQ(decode_b_for(vb.value, cfg, 4).error, Error::not_addressed);
        std::array<BPackage, 3> ball{};
        const auto nb = decode_b_all(vb.value, cfg, ball);
        ASSERT_TRUE(nb.ok());
        EXPECT_EQ(nb.value, 3u);
        EXPECT_EQ(ball[2].value.velocity, decode_b_for(bm, cfg, 3).value.value.velocity);

        const Bytes cm = take(buf, encode_c_reply(buf, cfg, kCtx, 3, 0, CommC{Vec6::Constant(1.25)}));
        const auto vc = decode_message(cm);
        ASSERT_TRUE(vc.ok());
        const auto c_v = decode_c_reply(vc.value, cfg);
        ASSERT_TRUE(c_v.ok());
        EXPECT_EQ(c_v.value.value.required_net_force, decode_c_reply(cm, cfg).value.value.required_net_force);

        const Bytes dm = take(buf, encode_d(buf, cfg, kCtx, 1, d));
        const auto vd = decode_message(dm);
        ASSERT_TRUE(vd.ok());
        EXPECT_EQ(decode_d_for(vd.value, cfg, 2).value.value.projection_torque,
                  decode_d_for(dm, cfg, 2).value.value.projection_torque);
        std::array<DPackage, 3> dall{};
        ASSERT_TRUE(decode_d_all(vd.value, cfg, dall).ok());
        EXPECT_EQ(dall[0].value.projection_torque, decode_d_for(dm, cfg, 1).value.value.projection_torque);

        // Checks after the CRC still run on a view: another type, another profile.
        EXPECT_EQ(decode_c_reply(vd.value, cfg).error, Error::wrong_type);
        EXPECT_EQ(decode_d_for(vd.value, config(p == Profile::compact16 ? Profile::full32 : Profile::compact16), 1).error,
                  Error::bad_profile);
    }

    Bytes buf(1500);
    Configure c;
    c.address = 7;
    c.session = 0x4242;
    const Bytes cfgm = take(buf, encode_configure(buf, kCtx, Profile::compact16, 0, c));
    const auto v = decode_message(cfgm);
    ASSERT_TRUE(v.ok());
    const auto x = decode_configure(v.value);
    ASSERT_TRUE(x.ok());
    EXPECT_EQ(x.value.body.address, 7);
    EXPECT_EQ(x.value.body.session, decode_configure(cfgm).value.body.session);
    EXPECT_EQ(decode_status_report(v.value).error, Error::wrong_type);
    EXPECT_EQ(decode_status_report(v.value).error, decode_status_report(cfgm).error);

    const Bytes st = take(buf, encode_status_report(buf, kCtx, Profile::compact16, 2,
                                                    {ModuleState::fault, ReportReason::fault_raised,
                                                     ReportResult::accepted, fault::encoder, 9}));
    const auto vs = decode_message(st);
    ASSERT_TRUE(vs.ok());
    EXPECT_EQ(decode_status_report(vs.value).value.body.fault_bits, fault::encoder);
    EXPECT_EQ(decode_status_report(vs.value).value.body.saturation_count, 9u);
    EXPECT_EQ(can_id_for_message(vs.value).value, can_id_for_message(st).value);
}

// The proof that a view decoder does not recompute the CRC, chosen over a call counter alone
// because it shows the behaviour itself: bytes changed after decode_message are read as they
// are now, while the byte form (which runs decode_message) rejects them. The counter then
// shows the cost: one CRC for decode_message, none for the view decoder.
TEST(ViewDecode, ViewDecoderDoesNotCheckTheCrcAgain) {
    const ProtocolConfig cfg = config(Profile::compact16);
    Bytes buf(1500);
    const std::array<CommD, 2> d{CommD{2.5}, CommD{-0.75}};
    Bytes m = take(buf, encode_d(buf, cfg, kCtx, 1, d));

    const std::uint64_t c0 = detail::crc32c_calls_on_this_thread();
    const auto v = decode_message(m);
    ASSERT_TRUE(v.ok());
    EXPECT_EQ(detail::crc32c_calls_on_this_thread() - c0, 1u);

    // Module 2's value 0xFF0A (-0.75 N·m) becomes 0x000A after the check.
    const std::size_t at = kHeaderBytes + kRangeBytes + package_bytes(Exchange::D, cfg.profile) + kPackageHeaderBytes;
    ASSERT_EQ(m[at], 0xFF);
    m[at] = 0x00;
    const std::uint64_t c1 = detail::crc32c_calls_on_this_thread();
    const auto x = decode_d_for(v.value, cfg, 2);
    const auto y = decode_d_joint_torque_for(v.value, cfg, 2);
    EXPECT_EQ(detail::crc32c_calls_on_this_thread(), c1) << "a view decoder computed a CRC";
    ASSERT_TRUE(x.ok() && y.ok());
    const double want = dequantize(0x000A, cfg.scales.torque, kMaxCode16);
    EXPECT_EQ(x.value.value.projection_torque, want);
    EXPECT_EQ(y.value.value.joint_torque, want);

    EXPECT_EQ(decode_d_for(m, cfg, 2).error, Error::bad_crc);
    EXPECT_EQ(decode_d_joint_torque_for(m, cfg, 2).error, Error::bad_crc);
    // The byte form is decode_message plus the view form: one CRC, not two.
    const std::uint64_t c2 = detail::crc32c_calls_on_this_thread();
    (void)decode_d_for(m, cfg, 2);
    EXPECT_EQ(detail::crc32c_calls_on_this_thread() - c2, 1u);
}

TEST(MaxPackages, FromTheTransportLimit) {
    // Raw Ethernet, 1500-byte MTU (also the default): (1500 - 16 - 2 - 4) / package bytes.
    EXPECT_EQ(max_packages_per_message(Exchange::B, Profile::compact16, 0, 1500), 43u);   // 1478 / 34
    EXPECT_EQ(max_packages_per_message(Exchange::B, Profile::full32, 0, 1500), 15u);      // 1478 / 94
    EXPECT_EQ(max_packages_per_message(Exchange::D, Profile::full32, 0, 1500), 246u);     // 1478 / 6
    EXPECT_EQ(max_packages_per_message(Exchange::D, Profile::compact16, 0, 1500), 254u);  // 369, capped
    EXPECT_EQ(max_packages_per_message(Exchange::B, Profile::compact16), 43u);
    EXPECT_EQ(max_packages_per_message(Exchange::B, Profile::compact16, 8, 1500), 43u);   // 1470 / 34
    // CAN FD, 64 bytes: (64 - 22) / package bytes.
    EXPECT_EQ(max_packages_per_message(Exchange::B, Profile::compact16, 0, 64), 1u);  // 42 / 34
    EXPECT_EQ(max_packages_per_message(Exchange::B, Profile::full32, 0, 64), 0u);     // a full32 B never fits
    EXPECT_EQ(max_packages_per_message(Exchange::D, Profile::compact16, 0, 64), 10u);  // 42 / 4
    EXPECT_EQ(max_packages_per_message(Exchange::D, Profile::full32, 0, 64), 7u);      // 42 / 6
    EXPECT_EQ(max_packages_per_message(Exchange::D, Profile::compact16, 8, 64), 8u);   // 34 / 4
    // Too small for one package: 0. Exactly one package fits at 22 + package bytes.
    for (std::size_t n : {std::size_t(0), std::size_t(8), std::size_t(22), std::size_t(25)})
        EXPECT_EQ(max_packages_per_message(Exchange::D, Profile::compact16, 0, n), 0u) << n;
    EXPECT_EQ(max_packages_per_message(Exchange::D, Profile::compact16, 0, 26), 1u);
    EXPECT_EQ(max_packages_per_message(Exchange::B, Profile::compact16, 0, 55), 0u);
    EXPECT_EQ(max_packages_per_message(Exchange::B, Profile::compact16, 0, 56), 1u);

    // The count it gives really is what fits: 10 D packages fill a 64-byte buffer, 11 do not.
    const ProtocolConfig cfg = config(Profile::compact16);
    std::array<CommD, 11> d{};
    std::array<std::uint8_t, 64> out{};
    const Encoded e = encode_d(out, cfg, {}, 1, std::span(d).first(10));
    ASSERT_TRUE(e.ok());
    EXPECT_EQ(e.length, 62u);
    EXPECT_EQ(encode_d(out, cfg, {}, 1, d).error, Error::buffer_too_small);
}

// ctc/pid's joint torque and VDC's D_k are one scaled value on the wire: identical bytes.
TEST(JointTorque, SameBytesAsProjectionTorque) {
    for (const Profile p : {Profile::compact16, Profile::full32}) {
        const ProtocolConfig cfg = config(p);
        // In range, on the step, beyond the scale (saturates), NaN (sent as 0, saturated).
        const std::array<double, 5> values{2.5, -0.75, 1e-7, 250.0, std::numeric_limits<double>::quiet_NaN()};
        std::array<CommD, 5> d{};
        std::array<JointTorqueCommand, 5> t{};
        for (std::size_t j = 0; j < values.size(); ++j) {
            d[j].projection_torque = values[j];
            t[j].joint_torque = values[j];
        }
        Bytes bd(1500), bt(1500);
        const Encoded ed = encode_d(bd, cfg, kCtx, 3, d);
        const Encoded et = encode_d_joint_torque(bt, cfg, kCtx, 3, t);
        ASSERT_TRUE(ed.ok() && et.ok());
        EXPECT_EQ(et.length, ed.length);
        EXPECT_EQ(et.saturated, ed.saturated);
        EXPECT_EQ(et.saturated, p == Profile::compact16 ? 2u : 1u);  // full32 carries 250 N·m
        bd.resize(ed.length);
        bt.resize(et.length);
        EXPECT_EQ(bt, bd);

        for (std::uint8_t k = 3; k < 8; ++k) {
            const auto jt = decode_d_joint_torque_for(bt, cfg, k);
            const auto dk = decode_d_for(bt, cfg, k);
            ASSERT_TRUE(jt.ok() && dk.ok());
            EXPECT_EQ(jt.value.value.joint_torque, dk.value.value.projection_torque);
            EXPECT_EQ(jt.value.address, k);
            EXPECT_EQ(jt.value.header.cycle, 1000u);
        }
        const double s = cfg.scales.torque;
        const double half = p == Profile::compact16 ? quantization_step(s, kMaxCode16) / 2 : 0.75 * std::ldexp(1.0, -24);
        EXPECT_NEAR(decode_d_joint_torque_for(bt, cfg, 4).value.value.joint_torque, -0.75, half);
        EXPECT_EQ(decode_d_joint_torque_for(bt, cfg, 2).error, Error::not_addressed);
    }
}
