// CiA 402 power state machine: statusword decoding, the device's transitions, and the host's
// sequencer driving a device to operation enabled, through faults, quick stop and disable.
#include <gtest/gtest.h>

#include <vector>

#include "vdcbus/canopen/cia402.hpp"
#include "vdcbus/canopen/cia402_device.hpp"
#include "vdcbus/canopen/cia402_sequencer.hpp"

using namespace vdc::canopen::cia402;

namespace {
constexpr std::int64_t kMs = 1'000'000;
}

TEST(Cia402State, DecodesWithTheProfileMasks) {
    EXPECT_EQ(decode_state(0x0000), State::not_ready_to_switch_on);
    EXPECT_EQ(decode_state(0x0040), State::switch_on_disabled);
    EXPECT_EQ(decode_state(0x0021), State::ready_to_switch_on);
    EXPECT_EQ(decode_state(0x0023), State::switched_on);
    EXPECT_EQ(decode_state(0x0027), State::operation_enabled);
    EXPECT_EQ(decode_state(0x0007), State::quick_stop_active);
    EXPECT_EQ(decode_state(0x000F), State::fault_reaction_active);
    EXPECT_EQ(decode_state(0x0008), State::fault);
    // Bits outside the masks do not matter (voltage, remote, warning, mode bits).
    EXPECT_EQ(decode_state(0x1237), State::operation_enabled);
    EXPECT_EQ(decode_state(0x0260), State::switch_on_disabled);
    EXPECT_EQ(decode_state(0x0218), State::fault);
    EXPECT_EQ(decode_state(0x0031), State::ready_to_switch_on);
    EXPECT_EQ(decode_state(0x0017), State::quick_stop_active);
    EXPECT_EQ(decode_state(0x0001), State::unknown);
    for (State s : {State::not_ready_to_switch_on, State::switch_on_disabled, State::ready_to_switch_on,
                    State::switched_on, State::operation_enabled, State::quick_stop_active,
                    State::fault_reaction_active, State::fault})
        EXPECT_EQ(decode_state(state_bits(s)), s) << to_string(s);
    EXPECT_STREQ(to_string(State::operation_enabled), "operation enabled");
}

TEST(Cia402Device, CommandsFromControlwordBits) {
    EXPECT_EQ(decode_command(0x0006, 0), Command::shutdown);
    EXPECT_EQ(decode_command(0x0007, 0), Command::switch_on);
    EXPECT_EQ(decode_command(0x000F, 0), Command::enable_operation);
    EXPECT_EQ(decode_command(0x0000, 0), Command::disable_voltage);
    EXPECT_EQ(decode_command(0x000D, 0), Command::disable_voltage);  // bit 1 low wins
    EXPECT_EQ(decode_command(0x0002, 0), Command::quick_stop);
    EXPECT_EQ(decode_command(0x000B, 0), Command::quick_stop);
    EXPECT_EQ(decode_command(0x0080, 0x0000), Command::fault_reset);
    EXPECT_EQ(decode_command(0x0080, 0x0080), Command::none);  // no edge
    EXPECT_EQ(decode_command(0x010F, 0), Command::enable_operation);  // halt does not change the command
}

TEST(Cia402Device, TransitionsOfTheProfile) {
    DevicePowerMachine d;
    EXPECT_EQ(d.state(), State::not_ready_to_switch_on);
    d.power_on();
    EXPECT_EQ(d.state(), State::switch_on_disabled);
    d.apply_controlword(0x000F);  // not allowed from switch on disabled
    EXPECT_EQ(d.state(), State::switch_on_disabled);
    d.apply_controlword(0x0006);  // 2
    EXPECT_EQ(d.state(), State::ready_to_switch_on);
    d.apply_controlword(0x0007);  // 3
    EXPECT_EQ(d.state(), State::switched_on);
    d.apply_controlword(0x000F);  // 4
    EXPECT_TRUE(d.operation_enabled());
    d.apply_controlword(0x0007);  // 5
    EXPECT_EQ(d.state(), State::switched_on);
    d.apply_controlword(0x0006);  // 6
    EXPECT_EQ(d.state(), State::ready_to_switch_on);
    d.apply_controlword(0x0000);  // 7
    EXPECT_EQ(d.state(), State::switch_on_disabled);
    d.apply_controlword(0x0006);
    d.apply_controlword(0x000F);  // 3 + 4 at once
    EXPECT_EQ(d.state(), State::operation_enabled);
    d.apply_controlword(0x0006);  // 8
    EXPECT_EQ(d.state(), State::ready_to_switch_on);
    d.apply_controlword(0x000F);
    d.apply_controlword(0x0000);  // 9
    EXPECT_EQ(d.state(), State::switch_on_disabled);
    d.apply_controlword(0x0006);
    d.apply_controlword(0x0007);
    d.apply_controlword(0x0002);  // 10
    EXPECT_EQ(d.state(), State::switch_on_disabled);
}

TEST(Cia402Device, QuickStopEndsInSwitchOnDisabledWithOptionCode2) {
    DevicePowerMachine d;
    d.power_on();
    d.apply_controlword(0x0006);
    d.apply_controlword(0x000F);
    d.apply_controlword(0x0002);  // 11
    EXPECT_EQ(d.state(), State::quick_stop_active);
    EXPECT_EQ(d.state_bits() & 0x6F, 0x07);
    EXPECT_FALSE(d.operation_enabled());
    d.tick();
    EXPECT_EQ(d.state(), State::quick_stop_active);
    d.tick();  // 12 (automatic)
    EXPECT_EQ(d.state(), State::switch_on_disabled);
}

TEST(Cia402Device, QuickStopOption6StaysAndCanReEnable) {
    DevicePowerMachine d;
    d.set_quick_stop_option(6);
    d.power_on();
    d.apply_controlword(0x0006);
    d.apply_controlword(0x000F);
    d.apply_controlword(0x0002);
    for (int i = 0; i < 5; ++i) d.tick();
    EXPECT_EQ(d.state(), State::quick_stop_active);
    d.apply_controlword(0x000F);  // 16
    EXPECT_EQ(d.state(), State::operation_enabled);
    d.apply_controlword(0x0002);
    d.apply_controlword(0x0000);  // 12 by command
    EXPECT_EQ(d.state(), State::switch_on_disabled);
}

TEST(Cia402Device, FaultNeedsARisingEdgeOfBit7AndNoCause) {
    DevicePowerMachine d;
    d.power_on();
    d.apply_controlword(0x0006);
    d.apply_controlword(0x000F);
    d.raise_fault(true);  // 13
    EXPECT_EQ(d.state(), State::fault_reaction_active);
    d.tick();  // 14
    EXPECT_EQ(d.state(), State::fault);
    d.apply_controlword(0x0080);  // the cause persists: refused
    EXPECT_EQ(d.state(), State::fault);
    d.clear_fault_cause();
    d.apply_controlword(0x0080);  // no edge (bit 7 already high)
    EXPECT_EQ(d.state(), State::fault);
    d.apply_controlword(0x0000);
    d.apply_controlword(0x0080);  // 15
    EXPECT_EQ(d.state(), State::switch_on_disabled);
}

namespace {
// The sequencer against a device, one controlword per cycle, the statusword of the previous
// cycle (as over PDOs: TPDO at SYNC, RPDO applied at the next SYNC).
struct Loop {
    DevicePowerMachine device;
    PowerSequencer seq;
    std::int64_t now = 0;
    std::vector<std::uint16_t> controlwords;
    explicit Loop(SequencerOptions o = {}) : seq(o) { device.power_on(); }
    void cycle(bool halt = false) {
        const std::uint16_t sw = device.state_bits() | 0x0200;
        const std::uint16_t c = seq.exec(sw, halt, now);
        controlwords.push_back(c);
        device.apply_controlword(c);
        device.tick();
        now += 10 * kMs;
    }
    void cycles(int n) {
        for (int i = 0; i < n; ++i) cycle();
    }
};
}  // namespace

TEST(Cia402Sequencer, ShutdownSwitchOnEnableOperation) {
    Loop l;
    l.seq.request(Target::operation_enabled, l.now);
    EXPECT_EQ(l.seq.progress(), Progress::in_progress);
    l.cycles(5);
    EXPECT_EQ(l.device.state(), State::operation_enabled);
    EXPECT_EQ(l.seq.progress(), Progress::reached);
    const std::vector<std::uint16_t> expected = {0x0006, 0x0007, 0x000F, 0x000F, 0x000F};
    EXPECT_EQ(l.controlwords, expected);
}

TEST(Cia402Sequencer, HaltBitOnlyWithEnableOperation) {
    Loop l;
    l.seq.request(Target::operation_enabled, l.now);
    l.cycle(true);
    l.cycle(true);
    l.cycle(true);
    EXPECT_EQ(l.controlwords, (std::vector<std::uint16_t>{0x0006, 0x0007, 0x010F}));
    EXPECT_EQ(l.device.state(), State::operation_enabled);
}

TEST(Cia402Sequencer, DisableSendsDisableVoltage) {
    Loop l;
    l.seq.request(Target::operation_enabled, l.now);
    l.cycles(4);
    l.seq.request(Target::disabled, l.now);
    l.cycle();
    EXPECT_EQ(l.controlwords.back(), 0x0000);
    EXPECT_EQ(l.device.state(), State::switch_on_disabled);
    l.cycle();
    EXPECT_EQ(l.seq.progress(), Progress::reached);
}

TEST(Cia402Sequencer, QuickStopThenReEnableGoesThroughSwitchOnDisabled) {
    Loop l;
    l.seq.request(Target::operation_enabled, l.now);
    l.cycles(4);
    l.seq.request(Target::quick_stop, l.now);
    l.cycle();
    EXPECT_EQ(l.controlwords.back(), 0x0002);
    EXPECT_EQ(l.device.state(), State::quick_stop_active);
    l.cycles(2);
    EXPECT_EQ(l.device.state(), State::switch_on_disabled);  // option code 2
    EXPECT_EQ(l.seq.progress(), Progress::reached);
    l.seq.request(Target::operation_enabled, l.now);
    l.cycles(4);
    EXPECT_EQ(l.device.state(), State::operation_enabled);
}

TEST(Cia402Sequencer, FaultResetIsARisingEdgeThenEnableAgain) {
    Loop l;
    l.seq.request(Target::operation_enabled, l.now);
    l.cycles(4);
    l.device.raise_fault();
    l.controlwords.clear();
    l.cycles(3);  // no reset requested: disable voltage, the drive stays in fault
    EXPECT_EQ(l.device.state(), State::fault);
    EXPECT_EQ(l.controlwords, (std::vector<std::uint16_t>{0x0000, 0x0000, 0x0000}));
    l.controlwords.clear();
    l.seq.request_fault_reset(l.now);
    l.cycles(5);
    EXPECT_EQ(l.device.state(), State::operation_enabled);
    EXPECT_EQ(l.controlwords, (std::vector<std::uint16_t>{0x0080, 0x0006, 0x0007, 0x000F, 0x000F}));
    EXPECT_FALSE(l.seq.fault_reset_pending());
}

TEST(Cia402Sequencer, FaultResetRetriesThenGivesUp) {
    SequencerOptions o;
    o.fault_reset_hold_ns = 20 * kMs;
    o.fault_reset_retries = 2;
    Loop l(o);
    l.device.raise_fault(true);  // the cause stays
    l.cycles(2);
    l.controlwords.clear();
    l.seq.request_fault_reset(l.now);
    l.cycles(12);
    EXPECT_EQ(l.device.state(), State::fault);
    EXPECT_TRUE(l.seq.fault_reset_failed());
    EXPECT_FALSE(l.seq.fault_reset_pending());
    // Each try: 0x0080 held for 20 ms (2 cycles), a cycle low, and again.
    int edges = 0;
    for (std::size_t i = 0; i < l.controlwords.size(); ++i)
        if ((l.controlwords[i] & 0x80) && (i == 0 || !(l.controlwords[i - 1] & 0x80))) ++edges;
    EXPECT_EQ(edges, 3);
}

TEST(Cia402Sequencer, EnableTimesOutWhenTheDriveDoesNotFollow) {
    SequencerOptions o;
    o.enable_timeout_ns = 100 * kMs;
    PowerSequencer seq(o);
    seq.request(Target::operation_enabled, 0);
    for (std::int64_t t = 0; t <= 100 * kMs; t += 10 * kMs) EXPECT_EQ(seq.exec(0x0040, false, t), 0x0006);
    EXPECT_EQ(seq.progress(), Progress::in_progress);
    seq.exec(0x0040, false, 110 * kMs);
    EXPECT_EQ(seq.progress(), Progress::timed_out);
}
