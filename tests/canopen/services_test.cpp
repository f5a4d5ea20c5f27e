// NMT commands and states, the NMT slave with its heartbeat producer, the heartbeat consumer,
// EMCY encoding and decoding, COB-ID classification.
#include <gtest/gtest.h>

#include "vdcbus/canopen/cob_id.hpp"
#include "vdcbus/canopen/emcy.hpp"
#include "vdcbus/canopen/heartbeat_consumer.hpp"
#include "vdcbus/canopen/nmt.hpp"

using namespace vdc::canopen;

namespace {
constexpr std::int64_t kMs = 1'000'000;
}

TEST(CobId, PredefinedConnectionSet) {
    EXPECT_EQ(cob::emcy(5), 0x085u);
    EXPECT_EQ(cob::tpdo(1, 5), 0x185u);
    EXPECT_EQ(cob::tpdo(2, 5), 0x285u);
    EXPECT_EQ(cob::tpdo(3, 5), 0x385u);
    EXPECT_EQ(cob::tpdo(4, 5), 0x485u);
    EXPECT_EQ(cob::rpdo(1, 5), 0x205u);
    EXPECT_EQ(cob::rpdo(2, 5), 0x305u);
    EXPECT_EQ(cob::rpdo(3, 5), 0x405u);
    EXPECT_EQ(cob::rpdo(4, 5), 0x505u);
    EXPECT_EQ(cob::sdo_tx(5), 0x585u);
    EXPECT_EQ(cob::sdo_rx(5), 0x605u);
    EXPECT_EQ(cob::heartbeat(5), 0x705u);
    EXPECT_EQ(classify_cob_id(0x000).function, CobFunction::nmt);
    EXPECT_EQ(classify_cob_id(0x080).function, CobFunction::sync);
    const CobInfo e = classify_cob_id(0x0FF);
    EXPECT_EQ(e.function, CobFunction::emcy);
    EXPECT_EQ(e.node, 127);
    const CobInfo t = classify_cob_id(0x38A);
    EXPECT_EQ(t.function, CobFunction::tpdo);
    EXPECT_EQ(t.pdo, 3);
    EXPECT_EQ(t.node, 10);
    EXPECT_EQ(classify_cob_id(0x505).function, CobFunction::rpdo);
    EXPECT_EQ(classify_cob_id(0x585).function, CobFunction::sdo_tx);
    EXPECT_EQ(classify_cob_id(0x605).function, CobFunction::sdo_rx);
    EXPECT_EQ(classify_cob_id(0x705).function, CobFunction::heartbeat);
    EXPECT_EQ(classify_cob_id(0x780).function, CobFunction::other);
}

TEST(Nmt, CommandFrames) {
    EXPECT_EQ(nmt_frame(NmtCommand::start, 5), make_frame(0x000, {0x01, 0x05}));
    EXPECT_EQ(nmt_frame(NmtCommand::stop, 5), make_frame(0x000, {0x02, 0x05}));
    EXPECT_EQ(nmt_frame(NmtCommand::enter_pre_operational, 0), make_frame(0x000, {0x80, 0x00}));
    EXPECT_EQ(nmt_frame(NmtCommand::reset_node, 5), make_frame(0x000, {0x81, 0x05}));
    EXPECT_EQ(nmt_frame(NmtCommand::reset_communication, 5), make_frame(0x000, {0x82, 0x05}));
    EXPECT_FALSE(parse_nmt(make_frame(0x000, {0x03, 0x05})));
    EXPECT_FALSE(parse_nmt(make_frame(0x000, {0x01})));
    EXPECT_EQ(parse_nmt(make_frame(0x000, {0x81, 0x07}))->node, 7);
}

TEST(Nmt, SlaveFollowsCommandsAddressedToIt) {
    NmtSlave s(5);
    EXPECT_EQ(s.state(), NmtState::boot_up);
    EXPECT_EQ(s.boot(0), make_frame(0x705, {0x00}));
    EXPECT_EQ(s.state(), NmtState::pre_operational);
    EXPECT_FALSE(s.pdo_allowed());
    EXPECT_TRUE(s.sdo_allowed());
    s.on_command(nmt_frame(NmtCommand::start, 6));  // another node
    EXPECT_EQ(s.state(), NmtState::pre_operational);
    s.on_command(nmt_frame(NmtCommand::start, 5));
    EXPECT_EQ(s.state(), NmtState::operational);
    EXPECT_TRUE(s.pdo_allowed());
    s.on_command(nmt_frame(NmtCommand::stop, 0));  // all nodes
    EXPECT_EQ(s.state(), NmtState::stopped);
    EXPECT_FALSE(s.sdo_allowed());
    s.on_command(nmt_frame(NmtCommand::enter_pre_operational, 5));
    EXPECT_EQ(s.state(), NmtState::pre_operational);
    EXPECT_EQ(s.on_command(nmt_frame(NmtCommand::reset_communication, 5)), NmtSlave::Reset::communication);
    EXPECT_EQ(s.state(), NmtState::boot_up);
    s.boot(0);
    EXPECT_EQ(s.on_command(nmt_frame(NmtCommand::reset_node, 0)), NmtSlave::Reset::node);
}

TEST(Nmt, HeartbeatProducerKeepsItsPeriod) {
    NmtSlave s(5);
    s.boot(0);
    EXPECT_FALSE(s.poll(99 * kMs, 100));
    const auto h = s.poll(100 * kMs, 100);
    ASSERT_TRUE(h);
    EXPECT_EQ(*h, make_frame(0x705, {0x7F}));
    s.on_command(nmt_frame(NmtCommand::start, 5));
    EXPECT_FALSE(s.poll(150 * kMs, 100));
    EXPECT_EQ(*s.poll(205 * kMs, 100), make_frame(0x705, {0x05}));  // late poll: no drift
    EXPECT_TRUE(s.poll(300 * kMs, 100));
    EXPECT_FALSE(s.poll(1000 * kMs, 0));  // producer time 0: off
    // A long gap gives one heartbeat, not a burst.
    EXPECT_TRUE(s.poll(2000 * kMs, 100));
    EXPECT_FALSE(s.poll(2001 * kMs, 100));
}

TEST(Nmt, HeartbeatParsing) {
    EXPECT_EQ(parse_heartbeat(make_frame(0x705, {0x05})), NmtState::operational);
    EXPECT_EQ(parse_heartbeat(make_frame(0x705, {0x85})), NmtState::operational);  // guarding toggle
    EXPECT_EQ(parse_heartbeat(make_frame(0x705, {0x00})), NmtState::boot_up);
    EXPECT_FALSE(parse_heartbeat(make_frame(0x705, {0x06})));
    EXPECT_FALSE(parse_heartbeat(make_frame(0x705, {0x05, 0x00})));
    EXPECT_FALSE(parse_heartbeat(make_frame(0x605, {0x05})));
    EXPECT_STREQ(to_string(NmtState::pre_operational), "pre-operational");
}

TEST(HeartbeatConsumer, TimesOutAfterTheConsumerTime) {
    HeartbeatConsumer c(5, 100 * kMs);
    EXPECT_FALSE(c.timed_out(10'000 * kMs));  // not armed
    c.start(0);
    EXPECT_FALSE(c.timed_out(100 * kMs));
    EXPECT_TRUE(c.timed_out(100 * kMs + 1));  // never heard: counted from start
    EXPECT_TRUE(c.on_frame(make_frame(0x705, {0x05}), 150 * kMs));
    EXPECT_FALSE(c.timed_out(250 * kMs));
    EXPECT_TRUE(c.timed_out(251 * kMs));
    EXPECT_EQ(c.state(), NmtState::operational);
    EXPECT_EQ(c.last_ns(), 150 * kMs);
    EXPECT_EQ(c.count(), 1u);
    EXPECT_FALSE(c.on_frame(make_frame(0x706, {0x05}), 200 * kMs));  // another node
    EXPECT_FALSE(c.on_frame(make_frame(0x705, {0x42}), 200 * kMs));  // not a state
    EXPECT_TRUE(c.on_frame(make_frame(0x705, {0x00}), 260 * kMs));  // the node rebooted
    EXPECT_EQ(c.boot_ups(), 1u);
    EXPECT_EQ(c.state(), NmtState::boot_up);
    c.stop();
    EXPECT_FALSE(c.timed_out(100'000 * kMs));
}

TEST(Emcy, EncodeDecodeRoundTrip) {
    const Emcy e{emcy_code::excess_torque, 0x21, {1, 2, 3, 4, 5}};
    const Frame f = emcy_frame(5, e);
    EXPECT_EQ(f, make_frame(0x085, {0x11, 0x83, 0x21, 1, 2, 3, 4, 5}));
    EXPECT_EQ(decode_emcy(f), e);
    EXPECT_FALSE(decode_emcy(make_frame(0x080, {0x11, 0x83, 0x21, 0, 0, 0, 0, 0})));  // SYNC
    EXPECT_FALSE(decode_emcy(make_frame(0x185, {0x11, 0x83})));
    const auto s = decode_emcy(make_frame(0x08A, {0x10, 0x43}));  // short: zeros past the end
    ASSERT_TRUE(s);
    EXPECT_EQ(s->error_code, 0x4310);
    EXPECT_EQ(s->error_register, 0);
}

TEST(Emcy, CodeTextsAndRegister) {
    EXPECT_STREQ(emcy_code_text(0x0000), "error reset or no error");
    EXPECT_STREQ(emcy_code_text(0x2310), "continuous over current");
    EXPECT_STREQ(emcy_code_text(0x2399), "current");
    EXPECT_STREQ(emcy_code_text(0x4310), "excess temperature of the drive");
    EXPECT_STREQ(emcy_code_text(0x4321), "temperature");
    EXPECT_STREQ(emcy_code_text(0x7305), "incremental sensor 1 fault (encoder)");
    EXPECT_STREQ(emcy_code_text(0x8130), "life guard error or heartbeat error");
    EXPECT_STREQ(emcy_code_text(0x8311), "excess torque");
    EXPECT_STREQ(emcy_code_text(0x8199), "monitoring: communication");
    EXPECT_STREQ(emcy_code_text(0xFF42), "device specific");
    EXPECT_EQ(error_register_for(0x2310), 0x03);
    EXPECT_EQ(error_register_for(0x3210), 0x05);
    EXPECT_EQ(error_register_for(0x4310), 0x09);
    EXPECT_EQ(error_register_for(0x8130), 0x11);
    EXPECT_EQ(error_register_for(0x8311), 0x21);
    EXPECT_EQ(error_register_for(0xFF01), 0x81);
    EXPECT_EQ(error_register_for(0x0000), 0x00);
    EXPECT_EQ(describe_emcy(Emcy{0x8311, 0x21, {0, 0, 0, 0, 0xAB}}),
              "0x8311 excess torque (register 0x21, manufacturer 00 00 00 00 AB)");
}
