// MasterNode against the real module nodes (vdc-moduled's ModuleNode) over the virtual bus, in
// virtual time: start-up, refusals, late / duplicate / foreign replies, faults, hold-then-stop,
// the stop, the summary, and the exactness of a whole tracking run.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <map>
#include <unistd.h>

#include "virtual_arm.hpp"
#include "vdcbus/core/in_process_arm.hpp"
#include "vdcbus/master/master_run.hpp"
#include "vdcbus/protocol/crc32c.hpp"
#include "vdcbus/protocol/cyclic.hpp"

using namespace vdc;
using namespace vdc::master;

namespace {
RobotDescription demo(std::size_t n = 6) {
    RobotDescription r = load_robot_file(std::string(VDCBUS_SOURCE_DIR) + "/robots/demo6.yaml");
    return n == 6 ? r : replicate_module(r, n);
}

MasterOptions options(const RobotDescription& r, double rate = 1000.0, Controller c = Controller::vdc,
                      proto::Profile p = proto::Profile::compact16) {
    MasterOptions o;
    o.robot = r;
    o.rate_hz = rate;
    o.duration_s = 1.0;
    o.controller = c;
    o.profile = p;
    return o;  // vdc-master's defaults otherwise (hold 50 cycles, deadlines 0.35/0.8 T, ...)
}

// The same with a short hold budget and `--on-loss stop`, for the tests of a run that ends
// when a module goes missing (recovery_test.cpp has --on-loss hold).
MasterOptions with_hold(MasterOptions o, std::uint32_t hold_cycles) {
    o.hold_cycles = hold_cycles;
    o.on_loss = OnLoss::stop;
    return o;
}

int state_of(const test::VirtualArm& arm, std::size_t k) { return static_cast<int>(arm.modules[k]->state()); }
}  // namespace

TEST(MasterNode, StartUpDiscoversDescribesConfiguresAndEnablesEveryModule) {
    const RobotDescription r = demo();
    test::VirtualArm arm(r, options(r));
    EXPECT_EQ(arm.start_up(), MasterPhase::running) << arm.node->error();
    ASSERT_EQ(arm.node->slots().size(), 6u);
    for (std::size_t k = 0; k < 6; ++k) {
        const ModuleSlot& s = arm.node->slots()[k];
        EXPECT_EQ(s.info.name, r.modules[k].name);
        EXPECT_EQ(s.info.address, k + 1);
        EXPECT_EQ(s.info.station, (drv::Address{test::module_mac(k), 0}));
        EXPECT_EQ(s.info.serial, "SN" + std::to_string(k + 1));
        EXPECT_EQ(s.state, SlotState::enabled);
        EXPECT_EQ(state_of(arm, k), static_cast<int>(moduled::State::enabled));
        EXPECT_EQ(arm.modules[k]->session(), arm.node->runtime().session);
        EXPECT_EQ(arm.modules[k]->address(), k + 1);
    }
    const auto messages = arm.node->take_messages();
    ASSERT_FALSE(messages.empty());
    EXPECT_EQ(messages.front(), "discovery attempt 1: 6 module(s) answered");
}

// The bus key on the master and every module: start-up and the cycles run as without it
// (every frame tagged both ways), and an A reply forged for module 2 with its MAC, for the
// current cycle and session, is refused for its tag, untagged or tagged with another key,
// and never counts as the module's (the run goes on, nothing held).
TEST(MasterNode, WithTheBusKeyEverywhereAForgedReplyIsRefused) {
    const RobotDescription r = demo(3);
    master::MasterOptions o = options(r);
    o.auth = proto::AuthKey{};
    o.auth->id = 1;
    o.auth->bytes.fill(0x5E);
    o.identity = drv::station_bytes(drv::Address{test::kMasterMac, 0});
    test::VirtualArm arm(r, o);
    ASSERT_EQ(arm.start_up(), MasterPhase::running) << arm.node->error();
    ASSERT_TRUE(arm.run_cycles(50));
    EXPECT_EQ(arm.node->counters().rejected_frames, 0u);
    proto::AuthKey forger = *o.auth;
    forger.bytes[3] ^= 1;
    for (int i = 0; i < 10; ++i) {
        std::array<std::uint8_t, 128> buf{};
        const auto& rt = arm.node->runtime();
        vdc::CommA fake;
        fake.joint_position = 1.0;
        const proto::Encoded e =
            proto::encode_a_reply(buf, rt.proto, {rt.cycle, rt.session, 4, {}}, 2, 0, fake);
        ASSERT_TRUE(e.ok());
        if (i % 2 == 0) {
            arm.inject_to_master(std::span<const std::uint8_t>(buf.data(), e.length), test::module_mac(1));
        } else {
            const proto::Encoded t = proto::add_auth_tag(buf, e.length, forger, test::module_mac(1));
            ASSERT_TRUE(t.ok());
            arm.inject_to_master(std::span<const std::uint8_t>(buf.data(), t.length), test::module_mac(1));
        }
        ASSERT_TRUE(arm.run_cycles(1));
    }
    ASSERT_TRUE(arm.run_cycles(50));
    EXPECT_EQ(arm.node->phase(), MasterPhase::running);
    EXPECT_EQ(arm.node->counters().auth_no_tag, 5u);
    EXPECT_EQ(arm.node->counters().auth_bad_tag, 5u);
    EXPECT_EQ(arm.node->counters().rejected_frames, 10u);
    EXPECT_EQ(arm.node->counters().duplicate_replies, 0u) << "a forged reply was taken for the module's";
    for (std::size_t k = 0; k < 3; ++k) EXPECT_EQ(arm.modules[k]->counters().auth_bad_tag + arm.modules[k]->counters().auth_no_tag, 0u);
    // The three nodes share one memo (as vdc-moduled's host does): each group frame's tag was
    // computed once, the other two checks reused it.
    EXPECT_GE(arm.group_tags.reused(), 2u * 3u * 100u);
}

namespace {
master::MasterOptions keyed(master::MasterOptions o, std::uint8_t nonce) {
    o.auth = proto::AuthKey{};
    o.auth->id = 1;
    o.auth->bytes.fill(0x5E);
    o.identity = drv::station_bytes(drv::Address{test::kMasterMac, 0});
    o.session_nonce.fill(nonce);
    return o;
}
}  // namespace

// With the bus key, a module's fault report counts only under its session key and with a
// management sequence after its last: one spoofed with its MAC (untagged, or tagged with
// another key) and one of its own earlier reports played again are refused, counted, and
// never hold the arm.
TEST(MasterNode, WithTheBusKeyASpoofedOrReplayedFaultReportIsRefused) {
    const RobotDescription r = demo(3);
    test::VirtualArm arm(r, keyed(options(r), 0x21));
    std::vector<std::vector<std::uint8_t>> reports;  // module 2's, from start-up
    arm.on_module_frame = [&](std::size_t k, const std::vector<std::uint8_t>& b) {
        if (k == 1 && b.size() > 1 && b[1] == static_cast<std::uint8_t>(proto::MsgType::status_report)) reports.push_back(b);
    };
    ASSERT_EQ(arm.start_up(), MasterPhase::running) << arm.node->error();
    arm.on_module_frame = nullptr;
    ASSERT_EQ(reports.size(), 2u);  // its acceptance of CONFIGURE and of ENABLE
    ASSERT_TRUE(arm.run_cycles(50));
    proto::AuthKey forger;
    forger.id = 1;
    forger.bytes.fill(0x5F);
    const auto& rt = arm.node->runtime();
    for (int i = 0; i < 3; ++i) {
        std::array<std::uint8_t, 128> buf{};
        const proto::StatusReport fault{proto::ModuleState::fault, proto::ReportReason::fault_raised,
                                        proto::ReportResult::accepted, proto::fault::over_temperature, 0};
        const proto::Encoded e = proto::encode_status_report(buf, {1000u + static_cast<std::uint32_t>(i), rt.session,
                                                                   4 | proto::kStatusFault, {}},
                                                             rt.proto.profile, 2, fault);
        ASSERT_TRUE(e.ok());
        arm.inject_to_master(std::span<const std::uint8_t>(buf.data(), e.length), test::module_mac(1));
        const proto::Encoded t = proto::add_auth_tag(buf, e.length, forger, test::module_mac(1));
        ASSERT_TRUE(t.ok());
        arm.inject_to_master(std::span<const std::uint8_t>(buf.data(), t.length), test::module_mac(1));
        arm.inject_to_master(reports[1], test::module_mac(1));  // its ENABLE acceptance again
        ASSERT_TRUE(arm.run_cycles(1));
    }
    ASSERT_TRUE(arm.run_cycles(50));
    const MasterCounters& c = arm.node->counters();
    EXPECT_EQ(arm.node->phase(), MasterPhase::running);
    EXPECT_TRUE(arm.node->events().empty()) << "a refused report held the arm";
    EXPECT_EQ(c.auth_no_tag, 3u);
    EXPECT_EQ(c.auth_bad_tag, 3u);
    EXPECT_EQ(c.management_not_newer, 3u);
    EXPECT_EQ(c.rejected_frames, 9u);
}

// Two runs with the same session id (the same virtual start time gives the same id) but their
// own nonces: module 2's A replies recorded in the first run, played into the second run for
// the same cycles just before the module's own, check under no key of the second session. The
// session id and the cycle would have let every one of them through.
TEST(MasterNode, WithTheBusKeyRepliesOfAnEarlierSessionAreRefused) {
    const RobotDescription r = demo(3);
    std::map<std::uint32_t, std::vector<std::uint8_t>> recorded;  // cycle → module 2's A reply
    std::uint16_t first_session = 0;
    {
        test::VirtualArm arm(r, keyed(options(r), 0x31));
        arm.on_module_frame = [&](std::size_t k, const std::vector<std::uint8_t>& b) {
            const auto v = proto::decode_message(b);
            if (k == 1 && v.ok() && v.value.header.type == proto::MsgType::a_reply) recorded[v.value.header.cycle] = b;
        };
        ASSERT_EQ(arm.start_up(), MasterPhase::running) << arm.node->error();
        ASSERT_TRUE(arm.run_cycles(100));
        first_session = arm.node->runtime().session;
    }
    test::VirtualArm arm(r, keyed(options(r), 0x32));
    std::size_t played = 0;
    arm.on_master_frame = [&](const master::TxFrame& f) {
        const auto v = proto::decode_message(f.message());
        if (!v.ok() || v.value.header.type != proto::MsgType::a_request) return;
        const auto it = recorded.find(v.value.header.cycle);
        if (it == recorded.end()) return;
        arm.inject_to_master(it->second, test::module_mac(1));
        ++played;
    };
    ASSERT_EQ(arm.start_up(), MasterPhase::running) << arm.node->error();
    ASSERT_EQ(arm.node->runtime().session, first_session);
    ASSERT_TRUE(arm.run_cycles(100));
    EXPECT_GE(played, 90u);
    const MasterCounters& c = arm.node->counters();
    EXPECT_EQ(c.auth_bad_tag, played);
    EXPECT_EQ(c.duplicate_replies, 0u) << "a reply of the first run was taken for the module's";
    EXPECT_EQ(arm.node->phase(), MasterPhase::running);
}

// A module faults and its fault reports are lost: its A and C replies still say so (FAULT set,
// ENABLED clear in the package status), and the master stops the arm on the first of them,
// naming the module and how it knew, instead of driving on with a joint that applies nothing.
TEST(MasterNode, AFaultWhoseReportIsLostIsSeenInTheModulesReplies) {
    const RobotDescription r = demo(3);
    test::VirtualArm arm(r, with_hold(options(r), 50));
    ASSERT_EQ(arm.start_up(), MasterPhase::running) << arm.node->error();
    ASSERT_TRUE(arm.run_cycles(100));
    arm.rewrite_module_frame = [](std::size_t k, std::vector<std::uint8_t>& b) {  // m2's reports are lost from now on
        if (k == 1 && b.size() > 1 && b[1] == static_cast<std::uint8_t>(proto::MsgType::status_report)) b.clear();
    };
    arm.joints[1]->fault_bits = drv::fault::over_current;  // latched: module m2 faults and says so only in its replies
    const std::uint64_t at = arm.node->runtime().cycles_run;
    arm.run_until([&] { return arm.finished(); }, 1'000'000'000);
    EXPECT_EQ(arm.node->phase(), MasterPhase::done);
    EXPECT_EQ(arm.node->outcome().stop, StopKind::fault);
    EXPECT_TRUE(arm.node->outcome().fault_in_reply);
    EXPECT_EQ(arm.node->outcome().module, 1);
    EXPECT_LE(arm.node->runtime().cycles_run - at, 2u) << "the master drove on with a faulted module";
    EXPECT_EQ(arm.node->describe(arm.node->outcome()),
              "module m2 (address 2) is in fault: its reply says so (FAULT set or ENABLED clear) and no fault report arrived");
}

// A joint that cannot follow (blocked: a collision) stops the arm once q_d − q passes its
// limits.following_error, whatever --on-loss, naming the joint, the error and the limit; with
// the same limit a free arm runs to its end.
TEST(MasterNode, AJointThatCannotFollowStopsTheArmAtItsFollowingErrorLimit) {
    RobotDescription r = demo(3);
    r.modules[1].limits.following_error = 0.02;  // rad; tracking here is ~1e-4
    {
        test::VirtualArm free_arm(r, options(r));
        ASSERT_EQ(free_arm.start_up(), MasterPhase::running) << free_arm.node->error();
        free_arm.run_until([&] { return free_arm.finished(); }, 3'000'000'000);
        EXPECT_EQ(free_arm.node->outcome().stop, StopKind::none) << free_arm.node->describe(free_arm.node->outcome());
    }
    test::VirtualArm arm(r, options(r));  // --on-loss hold (the default): still a stop
    ASSERT_EQ(arm.start_up(), MasterPhase::running) << arm.node->error();
    ASSERT_TRUE(arm.run_cycles(20));
    arm.faults[1].stuck = true;
    arm.run_until([&] { return arm.finished(); }, 3'000'000'000);
    EXPECT_EQ(arm.node->phase(), MasterPhase::done);
    const CycleOutcome& o = arm.node->outcome();
    EXPECT_EQ(o.stop, StopKind::following_error);
    EXPECT_EQ(o.module, 1);
    EXPECT_GT(std::abs(o.error), 0.02);
    EXPECT_LT(std::abs(o.error), 0.021) << "stopped late: one period's motion past the limit at most";
    EXPECT_NE(arm.node->describe(o).find("module m2 (address 2) following error"), std::string::npos) << arm.node->describe(o);
    EXPECT_NE(arm.node->describe(o).find("beyond its limit 0.02 rad (limits.following_error)"), std::string::npos);
    EXPECT_TRUE(arm.node->events().empty()) << "a following error is not held for a spare";
}

// A module that announces a descriptor of 4 GiB (or changes its total length between chunks):
// the master stops reading at once and says why, instead of holding whatever it is sent.
TEST(MasterNode, ADescriptorBeyondTheCapOrOfChangingLengthIsRefused) {
    const RobotDescription r = demo(3);
    for (const std::uint32_t total : {0xFFFFFFFFu, 0u}) {
        test::VirtualArm arm(r, options(r));
        int chunks = 0;
        arm.rewrite_module_frame = [&](std::size_t k, std::vector<std::uint8_t>& b) {
            if (k != 1 || b.size() < 24 || b[1] != static_cast<std::uint8_t>(proto::MsgType::descriptor_read_reply)) return;
            // total_length at payload offset 4; the second test changes it on the second chunk
            const std::uint32_t t = total != 0 ? total : (chunks++ == 0 ? 0x9000u : 0x9001u);
            for (int i = 0; i < 4; ++i) b[16 + 4 + static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(t >> (24 - 8 * i));
            const std::uint32_t crc = proto::crc32c(std::span<const std::uint8_t>(b).first(b.size() - 4));
            for (int i = 0; i < 4; ++i) b[b.size() - 4 + static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(crc >> (24 - 8 * i));
        };
        EXPECT_EQ(arm.start_up(), MasterPhase::failed);
        EXPECT_EQ(arm.node->exit_code(), 1);
        const std::string want = total != 0 ? "announces a descriptor of 4294967295 bytes, more than the 262144"
                                            : "total length changed from 36864 to 36865 bytes";
        EXPECT_NE(arm.node->error().find(want), std::string::npos) << arm.node->error();
        EXPECT_NE(arm.node->error().find("module m2"), std::string::npos) << arm.node->error();
    }
}

// A master with the bus key and modules without it: every answer comes untagged and is
// refused before it is used; the start-up fails saying why, not just how many answered.
TEST(MasterNode, WithAKeyUntaggedAnswersAreRefusedAndTheFailureSaysWhy) {
    const RobotDescription r = demo(3);
    master::MasterOptions o = options(r);
    o.auth = proto::AuthKey{};
    o.auth->bytes.fill(0x33);
    o.identity = drv::station_bytes(drv::Address{test::kMasterMac, 0});
    test::VirtualArm arm(r, o, moduled::ControllerMode::vdc, false);
    EXPECT_EQ(arm.start_up(), MasterPhase::failed);
    EXPECT_EQ(arm.node->exit_code(), 1);
    EXPECT_NE(arm.node->error().find("answer(s) came without a tag: their vdc-moduled runs without the bus key"),
              std::string::npos)
        << arm.node->error();
    EXPECT_GE(arm.node->counters().auth_no_tag, 3u);
    EXPECT_EQ(arm.node->slots().size(), 0u);
}

TEST(MasterNode, ModuleThatNeverAnswersFailsDiscoveryAndNamesTheCount) {
    const RobotDescription r = demo(3);
    test::VirtualArm arm(r, options(r));
    arm.faults[2].silent = true;
    EXPECT_EQ(arm.start_up(), MasterPhase::failed);
    EXPECT_EQ(arm.node->exit_code(), 1);
    EXPECT_EQ(arm.node->error(),
              "discovery: 2 module(s) answered, expected 3 (check the daemons, the interface and --modules)");
    // Five attempts, a window each (the defaults).
    const auto messages = arm.node->take_messages();
    EXPECT_EQ(messages.size(), 5u);
}

TEST(MasterNode, DescriptorDifferingFromRobotFileIsRefusedNamingModuleAndKey) {
    const RobotDescription on_bus = demo(3);
    RobotDescription file = on_bus;
    file.modules[1].proximal_link.mass += 0.1;
    test::VirtualArm arm(on_bus, options(file));
    EXPECT_EQ(arm.start_up(), MasterPhase::failed);
    EXPECT_EQ(arm.node->exit_code(), 1);
    const std::string& w = arm.node->error();
    EXPECT_NE(w.find("module m2"), std::string::npos) << w;
    EXPECT_NE(w.find("proximal_link.mass"), std::string::npos) << w;
    for (std::size_t k = 0; k < 3; ++k) EXPECT_NE(state_of(arm, k), static_cast<int>(moduled::State::enabled));
}

TEST(MasterNode, LateReplyIsHeldCountedLateAndTheArmRunsOn) {
    const RobotDescription r = demo(3);
    test::VirtualArm arm(r, options(r));
    ASSERT_EQ(arm.start_up(), MasterPhase::running) << arm.node->error();
    ASSERT_TRUE(arm.run_cycles(20));
    // Module 2's replies take 0.5 ms more for 3 cycles: after the A deadline (0.35 ms).
    arm.faults[1].extra_delay_ns = 500'000;
    ASSERT_TRUE(arm.run_cycles(3));
    arm.faults[1].extra_delay_ns = 0;
    ASSERT_TRUE(arm.run_cycles(20));
    EXPECT_EQ(arm.node->phase(), MasterPhase::running);
    EXPECT_GE(arm.node->counters().late_replies, 2u);
    EXPECT_EQ(arm.node->runtime().a_replies.total(1), 3u);  // three A replies missed, held
    EXPECT_EQ(arm.node->runtime().a_replies.total(0), 0u);
    EXPECT_EQ(arm.node->slots()[1].state, SlotState::enabled);
}

TEST(MasterNode, DuplicateReplyIsCountedAndChangesNothing) {
    const RobotDescription r = demo(3);
    test::VirtualArm arm(r, options(r));
    ASSERT_EQ(arm.start_up(), MasterPhase::running);
    arm.faults[0].duplicate = true;
    ASSERT_TRUE(arm.run_cycles(10));
    // A and C of module 1 arrive twice every cycle; the second of each is counted (the one
    // arriving after its exchange closed is counted late instead); the last cycle's C twin is
    // still on the wire when run_cycles returns.
    EXPECT_GE(arm.node->counters().duplicate_replies + arm.node->counters().late_replies, 2u * 10 - 1);
    EXPECT_EQ(arm.node->runtime().a_replies.total(0), 0u);
    EXPECT_EQ(arm.node->phase(), MasterPhase::running);
}

TEST(MasterNode, ReplyFromWrongMacOrSessionIsRejectedAndTheModuleHeldThenLost) {
    const RobotDescription r = demo(3);
    test::VirtualArm arm(r, with_hold(options(r), 5));
    ASSERT_EQ(arm.start_up(), MasterPhase::running);
    ASSERT_TRUE(arm.run_cycles(5));
    // A forged A reply with the right MAC but another session: rejected, no effect.
    std::array<std::uint8_t, 256> buf{};
    const MasterRuntime& m = arm.node->runtime();
    const auto e = proto::encode_a_reply(buf, m.proto, {m.cycle, static_cast<std::uint16_t>(m.session + 1), 2}, 3,
                                         proto::kPkgEnabled, CommA{9.0, false, 0.0});
    ASSERT_TRUE(e.ok());
    const auto rejected_before = arm.node->counters().rejected_frames;
    arm.inject_to_master(std::span<const std::uint8_t>(buf.data(), e.length), test::module_mac(2));
    ASSERT_TRUE(arm.run_cycles(2));
    EXPECT_EQ(arm.node->counters().rejected_frames, rejected_before + 1);
    EXPECT_LT(std::abs(arm.node->runtime().q[2]), 1.0);  // the forged 9 rad never reached q
    // Module 2 answers from another MAC from now on: every reply rejected, so it is held for
    // hold_cycles and lost on the next miss.
    arm.faults[1].wrong_source = true;
    ASSERT_TRUE(arm.run_cycles(20));
    EXPECT_EQ(arm.node->phase(), MasterPhase::done);
    EXPECT_EQ(arm.node->outcome().stop, StopKind::lost_a);
    EXPECT_EQ(arm.node->outcome().module, 1);
    EXPECT_EQ(arm.node->outcome().count, 6u);
    EXPECT_GE(arm.node->counters().rejected_frames, rejected_before + 1 + 6);
    EXPECT_EQ(arm.node->slots()[1].state, SlotState::lost);
}

TEST(MasterNode, HoldThenStopNamesTheModuleAndStopsEveryOther) {
    const RobotDescription r = demo(3);
    test::VirtualArm arm(r, with_hold(options(r), 3));
    ASSERT_EQ(arm.start_up(), MasterPhase::running);
    ASSERT_TRUE(arm.run_cycles(20));
    arm.faults[1].silent = true;
    // Held for 3 cycles (the slot says so), lost on the 4th.
    ASSERT_TRUE(arm.run_cycles(1));
    EXPECT_EQ(arm.node->slots()[1].state, SlotState::held);
    arm.run_until([&] { return arm.finished(); }, 1'000'000'000);
    ASSERT_EQ(arm.node->phase(), MasterPhase::done);
    const CycleOutcome& out = arm.node->outcome();
    EXPECT_EQ(out.stop, StopKind::lost_a);
    EXPECT_EQ(out.module, 1);
    EXPECT_EQ(out.count, 4u);
    EXPECT_EQ(arm.node->describe(out), "module m2 (address 2) lost: no A reply for 4 cycles");
    EXPECT_EQ(arm.node->runtime().cycles_run, 24u);
    // STOP reached the others: torque off, brake on.
    for (std::size_t k : {0u, 2u}) {
        EXPECT_FALSE(arm.joints[k]->enabled) << k;
        EXPECT_TRUE(arm.joints[k]->brake) << k;
    }
    EXPECT_EQ(arm.node->unacknowledged(), std::vector<std::string>{"m2 (no answer)"});
}

TEST(MasterNode, ModuleFaultStopsTheArmWithItsFaultBits) {
    const RobotDescription r = demo(3);
    MasterOptions o = options(r);
    o.on_loss = OnLoss::stop;
    test::VirtualArm arm(r, o);
    ASSERT_EQ(arm.start_up(), MasterPhase::running);
    ASSERT_TRUE(arm.run_cycles(10));
    arm.joints[2]->fault_bits = drv::fault::over_current;  // the drive trips
    arm.run_until([&] { return arm.finished(); }, 1'000'000'000);
    ASSERT_EQ(arm.node->phase(), MasterPhase::done);
    const CycleOutcome& out = arm.node->outcome();
    EXPECT_EQ(out.stop, StopKind::fault);
    EXPECT_EQ(out.module, 2);
    EXPECT_NE(out.fault_bits, 0u);
    const std::string why = arm.node->describe(out);
    EXPECT_EQ(why.rfind("module m3 (address 3) reported a fault (fault bits 0x", 0), 0u) << why;
    EXPECT_EQ(arm.node->slots()[2].state, SlotState::faulted);
    for (std::size_t k = 0; k < 3; ++k) EXPECT_FALSE(arm.joints[k]->enabled) << k;
}

TEST(MasterNode, InterruptEndsAtTheCycleBoundaryAndStopsTheArm) {
    const RobotDescription r = demo(2);
    test::VirtualArm arm(r, options(r));
    ASSERT_EQ(arm.start_up(), MasterPhase::running);
    ASSERT_TRUE(arm.run_cycles(10));
    arm.node->request_stop(15);  // what SIGTERM makes vdc-master's loop do
    arm.run_until([&] { return arm.finished(); }, 1'000'000'000);
    EXPECT_EQ(arm.node->outcome().stop, StopKind::interrupted);
    EXPECT_EQ(arm.node->describe(arm.node->outcome()), "interrupted by signal 15");
    EXPECT_EQ(arm.node->runtime().cycles_run, 10u);
    for (std::size_t k = 0; k < 2; ++k) EXPECT_TRUE(arm.joints[k]->brake) << k;
}

// Takeover: the master dies, every module's watchdog puts it in fault (torque off, brake on);
// a new master on the same interface RESETs them, configures a new session and runs the arm,
// with no module node restarted.
TEST(MasterNode, RestartedMasterResetsFaultedModulesAndRunsTheArm) {
    const RobotDescription r = demo(3);
    test::VirtualArm arm(r, options(r));
    ASSERT_EQ(arm.start_up(), MasterPhase::running);
    ASSERT_TRUE(arm.run_cycles(50));
    const std::uint16_t old_session = arm.node->runtime().session;
    arm.restart_master(options(r));
    arm.now += 1'000'000;  // a new session id (it is derived from the start time)
    arm.run_until([] { return false; }, 100'000'000);  // 100 ms: past the 50-period watchdog
    for (std::size_t k = 0; k < 3; ++k) {
        EXPECT_EQ(state_of(arm, k), static_cast<int>(moduled::State::fault)) << k;
        EXPECT_FALSE(arm.joints[k]->enabled) << k;
        EXPECT_TRUE(arm.joints[k]->brake) << k;
    }
    ASSERT_EQ(arm.start_up(), MasterPhase::running) << arm.node->error();
    const std::uint16_t new_session = arm.node->runtime().session;
    EXPECT_NE(new_session, old_session);
    for (std::size_t k = 0; k < 3; ++k) {
        EXPECT_EQ(state_of(arm, k), static_cast<int>(moduled::State::enabled)) << k;
        EXPECT_EQ(arm.modules[k]->session(), new_session) << k;
    }
    const auto messages = arm.node->take_messages();
    EXPECT_EQ(std::count_if(messages.begin(), messages.end(),
                            [](const std::string& m) { return m.find("RESET before CONFIGURE") != std::string::npos; }),
              3);
    ASSERT_TRUE(arm.run_cycles(500));
    EXPECT_EQ(arm.node->phase(), MasterPhase::running);
    for (std::size_t k = 0; k < 3; ++k) EXPECT_GE(arm.joints[k]->commands, 400) << k;
}

TEST(MasterNode, TrajectoryStartsOnlyFromACycleWithEveryAReply) {
    const RobotDescription r = demo(3);
    test::VirtualArm arm(r, options(r));
    arm.faults[1].extra_delay_ns = 500'000;  // module 2's first replies are all late
    ASSERT_EQ(arm.start_up(), MasterPhase::running);
    ASSERT_TRUE(arm.run_cycles(5));
    EXPECT_FALSE(arm.node->runtime().started);
    for (std::size_t k = 0; k < 3; ++k) EXPECT_EQ(arm.joints[k]->commands, 0) << "no D before the start";
    arm.faults[1].extra_delay_ns = 0;
    ASSERT_TRUE(arm.run_cycles(5));
    EXPECT_TRUE(arm.node->runtime().started);
    for (std::size_t k = 0; k < 3; ++k) EXPECT_GE(arm.joints[k]->commands, 3) << k;
}

TEST(MasterNode, SameInputsGiveTheSameBytes) {
    const RobotDescription r = demo(3);
    auto run = [&] {
        test::VirtualArm arm(r, options(r));
        std::uint64_t hash = 1469598103934665603ull, frames = 0;  // FNV-1a over every frame sent
        arm.on_master_frame = [&](const TxFrame& f) {
            ++frames;
            for (std::size_t i = 0; i < f.length; ++i) hash = (hash ^ f.bytes[i]) * 1099511628211ull;
        };
        EXPECT_EQ(arm.start_up(), MasterPhase::running);
        arm.run_cycles(200);
        return std::make_pair(hash, frames);
    };
    const auto a = run(), b = run();
    EXPECT_EQ(a, b);
    EXPECT_GT(a.second, 600u);  // A, B, D for 200 cycles plus start-up
}

// The whole loop is exact: every torque a module commands equals the in-process distributed
// law (the same core functions vdc-dynamics runs) fed with the values that crossed the wire,
// B quantized as the wire quantizes it, and so on around the loop. Differences are round-off
// of identical double operations: 1e-9 N·m is far below one wire quantum (compact16's torque
// step is ~3e-4 N·m) yet far above double round-off on ≲ 100 N·m values.
class ExactLoop : public ::testing::TestWithParam<proto::Profile> {};

TEST_P(ExactLoop, ModuleTorquesEqualTheInProcessLawOnTheWireValues) {
    const proto::Profile profile = GetParam();
    const RobotDescription r = demo();
    const double rate = 1000.0, dt = 1.0 / rate;
    const std::size_t n = r.modules.size();
    MasterOptions o = options(r, rate, Controller::vdc, profile);
    o.duration_s = 3.0;
    test::VirtualArm arm(r, o);
    for (std::size_t k = 0; k < n; ++k) arm.plant.q[k] = 0.05 * static_cast<double>(k);
    InProcessArm ref = make_in_process_arm(r.modules, r.gravity, r.base_mount, r.control, dt);
    std::vector<double> tau_ref(n, 0.0);
    bool pending = false;
    double worst_b = 0, worst_c = 0, worst_d = 0, worst_tau = 0;
    std::size_t checked = 0;
    std::vector<std::vector<std::uint8_t>> b_frames;
    std::array<std::uint8_t, 1600> buf{}, cbuf{};

    arm.on_master_frame = [&](const TxFrame& f) {
        const auto v = proto::decode_message(f.message());
        ASSERT_TRUE(v.ok());
        if (v.value.header.type == proto::MsgType::a_request && pending) {
            // The previous cycle's torques were applied: compare them with the reference.
            for (std::size_t k = 0; k < n; ++k) worst_tau = std::max(worst_tau, std::abs(arm.joints[k]->torque - tau_ref[k]));
            ++checked;
            pending = false;
        }
        if (v.value.header.type == proto::MsgType::b) b_frames.assign(1, std::vector<std::uint8_t>(f.bytes.begin(), f.bytes.begin() + f.length));
        if (v.value.header.type != proto::MsgType::d) return;
        // Only now: start-up frames come before the runtime exists (UBSan: a reference to null).
        const MasterRuntime& m = arm.node->runtime();
        // Step 2 on the master's decoded q, q̇ and its set-points, then B as the wire carries it.
        std::vector<CommB> b(n);
        required_velocities(ref.chain, ref.chain_data, std::span<const double>(m.q.data(), n),
                            std::span<const double>(m.qd.data(), n),
                            std::span<const JointSetpoint>(m.desired.data(), n), profile == proto::Profile::full32, b);
        const auto eb = proto::encode_b(buf, m.proto, {m.cycle, m.session, 2}, 1, std::span<const CommB>(b));
        ASSERT_TRUE(eb.ok());
        std::vector<CommC> c(n);
        for (std::size_t k = 0; k < n; ++k) {
            const auto bk = proto::decode_b_for(std::span<const std::uint8_t>(buf.data(), eb.length), m.proto,
                                                static_cast<std::uint8_t>(k + 1));
            const auto wk = proto::decode_b_for(b_frames.at(0), m.proto, static_cast<std::uint8_t>(k + 1));
            ASSERT_TRUE(bk.ok() && wk.ok()) << proto::to_string(bk.error) << " " << proto::to_string(wk.error);
            const CommB &x = bk.value.value, &y = wk.value.value;
            worst_b = std::max({worst_b, (x.velocity - y.velocity).cwiseAbs().maxCoeff(),
                                (x.required_velocity - y.required_velocity).cwiseAbs().maxCoeff(),
                                std::abs(x.required_joint_velocity - y.required_joint_velocity)});
            // Step 4 on the module's own q, q̇ (what its joint read this cycle).
            const CommC ck = required_net_force(ref.module_models[k], ref.module_data[k], arm.plant.q[k], arm.plant.qd[k],
                                                bk.value.value, dt);
            const auto ec = proto::encode_c_reply(cbuf, m.proto, {m.cycle, m.session, 2}, static_cast<std::uint8_t>(k + 1),
                                                  proto::kPkgEnabled, ck);
            const auto cq = proto::decode_c_reply(std::span<const std::uint8_t>(cbuf.data(), ec.length), m.proto);
            ASSERT_TRUE(cq.ok());
            c[k] = cq.value.value;
            worst_c = std::max(worst_c, (c[k].required_net_force - m.c[k].required_net_force).cwiseAbs().maxCoeff());
        }
        // Step 6 on those C, then D as the wire carries it, then Step 8.
        std::vector<CommD> d(n);
        projection_torques(ref.chain, ref.chain_data, c, d);
        const auto ed = proto::encode_d(buf, m.proto, {m.cycle, m.session, 2}, 1, std::span<const CommD>(d));
        for (std::size_t k = 0; k < n; ++k) {
            const auto dk = proto::decode_d_for(std::span<const std::uint8_t>(buf.data(), ed.length), m.proto,
                                                static_cast<std::uint8_t>(k + 1));
            const auto wk = proto::decode_d_for(f.message(), m.proto, static_cast<std::uint8_t>(k + 1));
            ASSERT_TRUE(dk.ok() && wk.ok());
            worst_d = std::max(worst_d, std::abs(dk.value.value.projection_torque - wk.value.value.projection_torque));
            const double tau = joint_control_torque(ref.module_models[k], ref.module_data[k], dk.value.value, dt);
            tau_ref[k] = std::clamp(tau, -r.modules[k].limits.torque, r.modules[k].limits.torque);
        }
        pending = true;
    };
    ASSERT_EQ(arm.start_up(), MasterPhase::running);
    ASSERT_TRUE(arm.run_cycles(2000));
    EXPECT_GE(checked, 1990u);
    EXPECT_LE(worst_b, 1e-9);
    EXPECT_LE(worst_c, 1e-9);
    EXPECT_LE(worst_d, 1e-9);
    EXPECT_LE(worst_tau, 1e-9);
    std::fprintf(stderr, "worst |B| %.3g |C| %.3g |D| %.3g |tau| %.3g over %zu cycles\n", worst_b, worst_c, worst_d,
                 worst_tau, checked);
    // And it tracks: the standard trajectory's 0.2 rad excursion followed within 0.02 rad.
    const MasterRuntime& m = arm.node->runtime();
    for (std::size_t k = 0; k < n; ++k) EXPECT_NEAR(arm.plant.q[k], m.desired[k].position, 0.02) << k;
}

INSTANTIATE_TEST_SUITE_P(Profiles, ExactLoop, ::testing::Values(proto::Profile::compact16, proto::Profile::full32),
                         [](const auto& i) { return std::string(i.param == proto::Profile::full32 ? "full32" : "compact16"); });

TEST(MasterNode, BaselinesDriveTorqueModeModulesAndTrack) {
    const RobotDescription r = demo();
    for (Controller c : {Controller::ctc, Controller::pid}) {
        MasterOptions o = options(r, 1000.0, c, proto::Profile::full32);
        o.duration_s = 3.0;  // still running when compared
        test::VirtualArm arm(r, o, moduled::ControllerMode::torque);
        ASSERT_EQ(arm.start_up(), MasterPhase::running) << arm.node->error();
        ASSERT_TRUE(arm.run_cycles(2000));
        arm.run_until([] { return false; }, 100'000);  // the last D reaches the modules (the next wake-up is later)
        const MasterRuntime& m = arm.node->runtime();
        double worst = 0;
        for (std::size_t k = 0; k < 6; ++k) {
            worst = std::max(worst, std::abs(arm.plant.q[k] - m.desired[k].position));
            // τ_k reached the joint as the master computed it (full32 torque quantum ≪ 1e-3).
            const auto& mc = arm.modules[k]->counters();
            EXPECT_NEAR(arm.joints[k]->torque, m.tau[k], 1e-3)
                << to_string(c) << " " << k << " d " << mc.d_received << " cmds " << mc.torque_commands << " refused "
                << mc.hardware_refusals << " ignored " << mc.ignored_in_state << " stale " << mc.stale_cycle << " dec "
                << mc.decode_errors;
        }
        EXPECT_LT(worst, c == Controller::ctc ? 0.02 : 0.05) << to_string(c);
    }
}

TEST(MasterNode, RunningAllocatesNothing) {
    for (Controller c : {Controller::vdc, Controller::ctc}) {
        const RobotDescription r = demo(3);
        test::VirtualArm arm(r, options(r, 1000.0, c, proto::Profile::compact16),
                             c == Controller::vdc ? moduled::ControllerMode::vdc : moduled::ControllerMode::torque);
        ASSERT_EQ(arm.start_up(), MasterPhase::running);
        {  // the counter is live in this binary: the assertion below can fail
            rt::AllocationGuard probe;
            auto p = std::make_unique<int>(1);
            ASSERT_EQ(probe.allocations(), 1u);
        }
        rt::SpscRing<CycleRecord> ring(4096);
        arm.node->set_cycle_ring(&ring);
        ASSERT_TRUE(arm.run_cycles(1000));
        EXPECT_GT(arm.running_calls, 3000u);
        EXPECT_EQ(arm.running_allocations, 0u) << to_string(c);
    }
}

// The edge's summary of a stopped run: the JSON contract's keys and the CSV's columns.
TEST(MasterNode, SummaryAndLogOfAStoppedRun) {
    const RobotDescription r = demo(3);
    MasterOptions o = options(r);
    o.hold_cycles = 3;
    o.on_loss = OnLoss::stop;
    o.robot.reset();  // no robot file: natural-sort order, default gravity
    o.expected_modules = 3;
    const std::string csv = "/tmp/vdc_master_node_test_" + std::to_string(::getpid()) + ".csv";
    test::VirtualArm arm(r, o);
    rt::SpscRing<CycleRecord> ring(4096);
    LogWriter log(ring, 3, csv, false);
    log.start();
    arm.node->set_cycle_ring(&ring);
    ASSERT_EQ(arm.start_up(), MasterPhase::running);
    ASSERT_TRUE(arm.run_cycles(20));
    arm.faults[1].silent = true;
    arm.run_until([&] { return arm.finished(); }, 1'000'000'000);
    drv::Counters transport;
    transport.rx_queue_overflows = 7;
    const RunSummary s = summarize(*arm.node, o, &log, transport);
    EXPECT_EQ(s.cycles, 24u);
    EXPECT_EQ(*s.lost_module, "m2");
    EXPECT_EQ(*s.stopped_reason, "module m2 (address 2) lost: no A reply for 4 cycles");
    EXPECT_GE(s.lost_per_module[1], 4u);
    EXPECT_EQ(s.master_side.kernel_drops, 7u);
    const std::string json = summary_json(s);
    for (const char* key : {"\"modules\"", "\"rate_hz\"", "\"duration_s\"", "\"cycles\"", "\"missed_deadlines\"",
                            "\"comm_us\"", "\"p999\"", "\"wakeup_latency_us\"", "\"lost_replies\"", "\"per_module\"",
                            "\"tracking_rms_rad\"", "\"tracking_max_rad\"", "\"tracking_rms_first_half_rad\"",
                            "\"tracking_rms_second_half_rad\"", "\"controller\"", "\"profile\"", "\"stopped_reason\"",
                            "\"lost_module\"", "\"master_side\"", "\"kernel_drops\"", "\"send_errors\""})
        EXPECT_NE(json.find(key), std::string::npos) << key << " not in\n" << json;
    std::ifstream cf(csv);
    std::string header, line;
    std::getline(cf, header);
    EXPECT_EQ(header.rfind("cycle,t_s,q_1,q_2,q_3,", 0), 0u) << header;
    std::size_t rows = 0;
    while (std::getline(cf, line)) ++rows;
    EXPECT_EQ(rows, s.cycles);
    std::remove(csv.c_str());
}

TEST(MasterNode, OptionsOutsideTheirRangeAreRefusedWithExitCodeTwo) {
    const RobotDescription r = demo(3);
    MasterOptions o = options(r);
    o.a_deadline_fraction = 0.9;  // after the C deadline
    try {
        MasterNode node(o, {}, 1500);
        FAIL() << "accepted";
    } catch (const MasterError& e) {
        EXPECT_EQ(e.exit_code(), 2);
        EXPECT_NE(std::string(e.what()).find("--a-deadline"), std::string::npos) << e.what();
    }
    // A transport whose frames cannot carry one B package (e.g. classic CAN's 8 bytes).
    try {
        MasterNode node(options(r), {}, 8);
        FAIL() << "accepted";
    } catch (const MasterError& e) {
        EXPECT_EQ(e.exit_code(), 2);
    }
}
