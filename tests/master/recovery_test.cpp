// Recovery (--on-loss hold) of MasterNode against the real module nodes, in virtual time: a
// module that drops out holds the arm, the same module back or a fitting spare is configured
// into the session and the arm resumes without a torque step; a spare that does not fit is
// refused naming the field and both values (docs/master.md, "Recovery").
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <iostream>

#include "virtual_arm.hpp"

using namespace vdc;
using namespace vdc::master;

namespace {

RobotDescription demo(std::size_t n) {
    return replicate_module(load_robot_file(std::string(VDCBUS_SOURCE_DIR) + "/robots/demo6.yaml"), n);
}

MasterOptions options(const RobotDescription& r, double duration_s, bool auto_resume, bool keyed = false) {
    MasterOptions o;
    o.robot = r;
    o.duration_s = duration_s;
    o.auto_resume = auto_resume;
    if (keyed) {  // the bus key on the master and every module (and spare): session keys
        o.auth = proto::AuthKey{};
        o.auth->id = 2;
        o.auth->bytes.fill(0x6B);
        o.identity = drv::station_bytes(drv::Address{test::kMasterMac, 0});
        o.session_nonce.fill(0x44);
    }
    return o;  // vdc-master's defaults otherwise: --on-loss hold, 50 hold cycles, 0.5 s ramp
}

std::vector<RecoveryKind> kinds(const MasterNode& node) {
    std::vector<RecoveryKind> k;
    for (const auto& e : node.events()) k.push_back(e.kind);
    return k;
}

// Steps one control cycle at a time, keeping what the tests judge: the tracking error of the
// master's running cycles, and how much the torque that holds the arm (gravity + drive offset)
// changes from one period to the next along the way.
struct Observer {
    test::VirtualArm& arm;
    double sum_sq = 0.0;
    std::size_t samples = 0;
    std::vector<double> max_holding_change;
    std::vector<double> last_holding;

    explicit Observer(test::VirtualArm& a) : arm(a), max_holding_change(a.modules.size(), 0.0) {}
    void cycles(std::size_t count) {
        for (std::size_t i = 0; i < count && !arm.finished(); ++i) {
            ASSERT_TRUE(arm.run_cycles(1));
            const MasterRuntime& m = arm.node->runtime();
            if (arm.node->phase() != MasterPhase::running || !m.started) continue;
            for (std::size_t k = 0; k < m.n; ++k) {
                const double e = m.q[k] - m.desired[k].position;
                sum_sq += e * e;
                ++samples;
            }
            const std::vector<double> h = arm.plant.holding_torque(arm.plant.q);
            if (!last_holding.empty())
                for (std::size_t k = 0; k < h.size(); ++k)
                    max_holding_change[k] = std::max(max_holding_change[k], std::abs(h[k] - last_holding[k]));
            last_holding = h;
        }
    }
    double rms() const { return samples ? std::sqrt(sum_sq / static_cast<double>(samples)) : 0.0; }
    void reset_tracking() {
        sum_sq = 0.0;
        samples = 0;
    }
};

// Runs until the node is in `phase`, one cycle at a time; false if `max_cycles` pass first.
bool until_phase(test::VirtualArm& arm, MasterPhase phase, std::size_t max_cycles) {
    for (std::size_t i = 0; i < max_cycles; ++i) {
        if (arm.node->phase() == phase) return true;
        if (arm.finished() || !arm.run_cycles(1)) return arm.node->phase() == phase;
    }
    return arm.node->phase() == phase;
}

}  // namespace

// The cable of module m2 is pulled mid-trajectory and plugged back 1 s later; --auto-resume.
TEST(Recovery, UnpluggedModuleHoldsTheArmAndResumesWhenItIsBackWithoutATorqueStep) {
    const RobotDescription r = demo(3);
    MasterOptions o = options(r, 6.0, true);
    // full32: the values on the wire are floats (2⁻²⁴ relative), so what is judged below is the
    // resume itself, not compact16's 3 mN·m torque quantum.
    o.profile = proto::Profile::full32;
    test::VirtualArm arm(r, o);
    ASSERT_EQ(arm.start_up(), MasterPhase::running);
    Observer obs(arm);
    obs.cycles(1500);
    const double rms_before = obs.rms();
    ASSERT_GT(rms_before, 0.0);

    arm.faults[1].unplugged = true;
    const std::uint64_t pulled_at = arm.node->runtime().cycles_run;
    // Lost after hold_cycles + 1 missed replies; the STOP reaches the others in the same cycle.
    ASSERT_TRUE(until_phase(arm, MasterPhase::held, o.hold_cycles + 3));
    EXPECT_LE(arm.node->runtime().cycles_run - pulled_at, o.hold_cycles + 2);
    ASSERT_TRUE(arm.run_cycles(2));
    for (std::size_t k : {0u, 2u}) {
        EXPECT_FALSE(arm.joints[k]->enabled) << k;
        EXPECT_TRUE(arm.joints[k]->brake) << k;
    }
    // m2 itself: its own watchdog (no D for 50 periods) switched it off.
    ASSERT_TRUE(arm.run_cycles(o.hold_cycles));
    EXPECT_EQ(arm.modules[1]->state(), moduled::State::fault);
    EXPECT_TRUE(arm.joints[1]->brake);
    ASSERT_EQ(arm.node->events().size(), 1u);
    EXPECT_EQ(arm.node->events()[0].kind, RecoveryKind::hold);
    EXPECT_EQ(arm.node->events()[0].module_name, "m2");

    // Held: the bus stays alive (A every cycle), the brakes hold the pose, no torque goes out.
    int a_requests = 0, torque_messages = 0;
    arm.on_master_frame = [&](const TxFrame& f) {
        const auto v = proto::decode_message(f.message());
        if (!v.ok()) return;
        a_requests += v.value.header.type == proto::MsgType::a_request;
        torque_messages += v.value.header.type == proto::MsgType::b || v.value.header.type == proto::MsgType::d;
    };
    const std::vector<double> q_held = arm.plant.q;
    ASSERT_TRUE(arm.run_cycles(900));
    EXPECT_EQ(arm.node->phase(), MasterPhase::held);
    EXPECT_EQ(a_requests, 900);
    EXPECT_EQ(torque_messages, 0);
    for (std::size_t k = 0; k < 3; ++k) EXPECT_EQ(arm.plant.q[k], q_held[k]) << k;

    // Plugged back: found by the rediscovery, RESET (it is in fault), configured, resumed.
    arm.on_master_frame = nullptr;
    std::vector<int> commands_before;
    for (const auto& j : arm.joints) commands_before.push_back(j->commands);
    arm.faults[1].unplugged = false;
    ASSERT_TRUE(until_phase(arm, MasterPhase::running, 1000)) << to_string(arm.node->phase());
    EXPECT_EQ(kinds(*arm.node), (std::vector<RecoveryKind>{RecoveryKind::hold, RecoveryKind::replacement_accepted,
                                                          RecoveryKind::resumed}));
    EXPECT_EQ(arm.node->events()[1].serial_before, "SN2");
    EXPECT_EQ(arm.node->events()[1].serial_after, "SN2");
    EXPECT_EQ(arm.modules[1]->state(), moduled::State::enabled);

    // The first torque of each joint after the resume is the one that holds the pose the brakes
    // held (the time warp starts the trajectory at rest): it differs from it by no more than
    // that holding torque changed in one period of the motion before the fault.
    std::vector<double> first(3, NAN);
    std::vector<double> q_first;
    for (int i = 0; i < 20 && std::any_of(first.begin(), first.end(), [](double v) { return std::isnan(v); }); ++i) {
        ASSERT_TRUE(arm.run_cycles(1));
        for (std::size_t k = 0; k < 3; ++k)
            if (std::isnan(first[k]) && arm.joints[k]->commands > commands_before[k]) {
                first[k] = arm.joints[k]->torque;
                if (q_first.empty()) q_first = arm.plant.q;
            }
    }
    ASSERT_FALSE(q_first.empty());
    // Plus the rounding of full32's float wire values (2⁻²⁴ relative): 2⁻²²·(1 N·m + |τ_hold|)
    // covers the few roundings that reach a torque of that size (seen: 1.1e-9 N·m on joint 1,
    // whose holding torque does not change with the pose at all).
    const std::vector<double> hold = arm.plant.holding_torque(q_held);
    for (std::size_t k = 0; k < 3; ++k) {
        ASSERT_FALSE(std::isnan(first[k])) << k;
        const double rounding = std::ldexp(1.0 + std::abs(hold[k]), -22);
        std::cout << "joint " << k + 1 << ": torque step at resume " << std::abs(first[k] - hold[k])
                  << " N·m, holding torque's largest change in one period " << obs.max_holding_change[k] << "\n";
        EXPECT_LE(std::abs(first[k] - hold[k]), obs.max_holding_change[k] + rounding)
            << "joint " << k + 1 << ": first torque " << first[k] << ", holding torque " << hold[k];
    }
    // And it tracks again: over the next 3 s the error is within twice that before the fault.
    const std::uint64_t allocations_at_resume = arm.running_allocations, calls_at_resume = arm.running_calls;
    obs.reset_tracking();
    obs.cycles(3000);
    EXPECT_EQ(arm.node->phase(), MasterPhase::running);
    // The cycles after a resume are the same real-time path as before: nothing allocated (the
    // hold and the resume neither: HoldAndResumeAllocateNothing... below).
    EXPECT_EQ(arm.running_allocations, allocations_at_resume);
    EXPECT_GT(arm.running_calls, calls_at_resume + 5000u);
    std::cout << "tracking RMS before the fault " << rms_before << " rad, after the resume " << obs.rms() << " rad\n";
    EXPECT_LE(obs.rms(), 2.0 * rms_before) << "before " << rms_before;
}

// A spare whose tip is 1 cm further out cannot take m3's place: every B the master computes
// would be wrong. It is refused naming the field and both values, and the arm stays held.
TEST(Recovery, SpareWithOtherKinematicsIsRefusedNamingTheFieldAndBothValues) {
    const RobotDescription r = demo(3);
    MasterOptions o = options(r, 3.0, true);
    test::VirtualArm arm(r, o);
    ASSERT_EQ(arm.start_up(), MasterPhase::running);
    ASSERT_TRUE(arm.run_cycles(500));
    arm.faults[2].unplugged = true;
    ASSERT_TRUE(until_phase(arm, MasterPhase::held, o.hold_cycles + 3));
    ModuleDescriptor spare = r.modules[2];
    spare.tip_frame.p.z() += 0.01;
    arm.replace_module(2, spare, "SPARE-1");
    arm.faults[2].unplugged = false;
    ASSERT_TRUE(arm.run_until([&] { return arm.node->events().size() >= 2 || arm.finished(); }, 2'000'000'000));
    ASSERT_EQ(arm.node->events().size(), 2u);
    const RecoveryEvent& e = arm.node->events()[1];
    EXPECT_EQ(e.kind, RecoveryKind::replacement_refused);
    EXPECT_EQ(e.module_name, "m3");
    EXPECT_EQ(e.field, "tip_frame.xyz[2]");
    EXPECT_EQ(e.expected, "0.09");
    EXPECT_EQ(std::stod(e.got.str()), 0.09 + 0.01);
    EXPECT_NE(e.reason.find("m3"), std::string::npos) << e.reason;
    EXPECT_NE(e.reason.find("tip_frame.xyz[2]"), std::string::npos) << e.reason;
    EXPECT_NE(e.reason.find("SPARE-1"), std::string::npos) << e.reason;
    // Refused once, not read again at every rediscovery; the arm stays held to the end.
    arm.run_until([&] { return arm.finished(); }, 5'000'000'000);
    EXPECT_EQ(arm.node->phase(), MasterPhase::done);
    EXPECT_EQ(arm.node->events().size(), 2u);
    EXPECT_TRUE(arm.node->ended_held());
    EXPECT_EQ(arm.node->outcome().stop, StopKind::lost_a);
    EXPECT_EQ(arm.node->outcome().module, 2);
    EXPECT_EQ(arm.modules[2]->state(), moduled::State::discovered);  // never configured
    for (std::size_t k = 0; k < 3; ++k) EXPECT_TRUE(arm.joints[k]->brake) << k;
}

// A spare with another serial and other dynamics fits (its dynamics are its own nominal
// parameters); without --auto-resume the arm waits for the operator, who cannot resume while
// a position is vacant.
namespace {

void spare_is_accepted_and_the_operator_resumes(bool keyed) {
    const RobotDescription r = demo(3);
    test::VirtualArm arm(r, options(r, 5.0, false, keyed));
    ASSERT_EQ(arm.start_up(), MasterPhase::running);
    ASSERT_TRUE(arm.run_cycles(500));
    arm.faults[1].unplugged = true;
    ASSERT_TRUE(until_phase(arm, MasterPhase::held, 60));
    (void)arm.node->take_messages();
    EXPECT_EQ(arm.request_resume(), 0u);  // m2 is still vacant
    const auto refused = arm.node->take_messages();
    ASSERT_EQ(refused.size(), 1u);
    EXPECT_EQ(refused[0], "resume refused: position m2 (address 2) is vacant");
    EXPECT_EQ(arm.node->phase(), MasterPhase::held);

    ModuleDescriptor spare = r.modules[1];
    spare.distal_link.mass *= 1.05;
    arm.replace_module(1, spare, "SPARE-7");
    arm.faults[1].unplugged = false;
    ASSERT_TRUE(arm.run_until([&] { return arm.node->events().size() >= 2; }, 2'000'000'000));
    const RecoveryEvent& e = arm.node->events()[1];
    EXPECT_EQ(e.kind, RecoveryKind::replacement_accepted);
    EXPECT_EQ(e.serial_before, "SN2");
    EXPECT_EQ(e.serial_after, "SPARE-7");
    EXPECT_EQ(arm.node->slots()[1].info.serial, "SPARE-7");
    EXPECT_EQ(arm.node->slots()[1].state, SlotState::configured);
    const auto messages = arm.node->take_messages();
    EXPECT_TRUE(std::any_of(messages.begin(), messages.end(), [](const std::string& m) {
        return m.find("its dynamics differ (distal_link.mass)") != std::string::npos;
    }));
    // Filled, but held until the operator says so.
    ASSERT_TRUE(arm.run_cycles(300));
    EXPECT_EQ(arm.node->phase(), MasterPhase::held);
    EXPECT_EQ(arm.modules[1]->state(), moduled::State::configured);
    // ENABLE, broadcast; with the key one per module under its key (the spare's from its nonce).
    EXPECT_EQ(arm.request_resume(), keyed ? 3u : 1u);

    ASSERT_TRUE(until_phase(arm, MasterPhase::running, 20));
    ASSERT_TRUE(arm.run_cycles(1000));
    EXPECT_EQ(arm.node->phase(), MasterPhase::running);
    for (std::size_t k = 0; k < 3; ++k) EXPECT_EQ(arm.modules[k]->state(), moduled::State::enabled) << k;
    EXPECT_GT(arm.joints[1]->commands, 900);
    // It tracks: 10 % of the 0.1 rad amplitude bounds a controller that does not.
    const MasterRuntime& m = arm.node->runtime();
    for (std::size_t k = 0; k < 3; ++k) EXPECT_LT(std::abs(m.q[k] - m.desired[k].position), 0.01) << k;
    arm.run_until([&] { return arm.finished(); }, 10'000'000'000);
    EXPECT_EQ(arm.node->outcome().stop, StopKind::none);
    EXPECT_FALSE(arm.node->ended_held());
    EXPECT_EQ(arm.node->counters().auth_bad_tag + arm.node->counters().auth_no_session, 0u);
    for (std::size_t k = 0; k < 3; ++k) {
        const auto& c = arm.modules[k]->counters();
        EXPECT_EQ(c.auth_bad_tag + c.auth_no_tag + c.auth_unconfirmed + c.management_not_newer, 0u) << k;
    }
}

// A drive fault stops its module; the module itself is the replacement of itself: RESET clears
// the latched fault, and the arm resumes.
void faulted_module_is_reset_and_the_arm_resumes(bool keyed) {
    const RobotDescription r = demo(3);
    test::VirtualArm arm(r, options(r, 3.0, true, keyed));
    ASSERT_EQ(arm.start_up(), MasterPhase::running);
    ASSERT_TRUE(arm.run_cycles(300));
    arm.joints[2]->fault_bits = drv::fault::over_current;  // latched until RESET clears it
    ASSERT_TRUE(until_phase(arm, MasterPhase::held, 5));
    ASSERT_EQ(arm.node->events().size(), 1u);
    EXPECT_NE(arm.node->events()[0].reason.find("reported a fault"), std::string::npos) << arm.node->events()[0].reason;
    EXPECT_EQ(arm.node->slots()[2].state, SlotState::faulted);
    ASSERT_TRUE(until_phase(arm, MasterPhase::running, 1000));
    EXPECT_EQ(kinds(*arm.node), (std::vector<RecoveryKind>{RecoveryKind::hold, RecoveryKind::replacement_accepted,
                                                          RecoveryKind::resumed}));
    EXPECT_EQ(arm.joints[2]->fault_bits, 0u);
    ASSERT_TRUE(arm.run_cycles(500));
    EXPECT_EQ(arm.node->phase(), MasterPhase::running);
}

}  // namespace

TEST(Recovery, SpareWithOtherDynamicsIsAcceptedAndTheOperatorResumes) { spare_is_accepted_and_the_operator_resumes(false); }
// With the bus key: the spare's CONFIGURE and acceptance bring a new key for its MAC, and the
// resume's ENABLE, one per module, confirms it into the running session.
TEST(Recovery, WithTheBusKeyASpareIsKeyedIntoTheSessionAndTheArmResumes) {
    spare_is_accepted_and_the_operator_resumes(true);
}
TEST(Recovery, FaultedModuleIsResetAndTheArmResumes) { faulted_module_is_reset_and_the_arm_resumes(false); }
TEST(Recovery, WithTheBusKeyAFaultedModuleIsResetUnderItsKeyAndTheArmResumes) {
    faulted_module_is_reset_and_the_arm_resumes(true);
}

// --on-loss stop keeps the behaviour scripts rely on: the run ends, nothing is rediscovered.
TEST(Recovery, OnLossStopEndsTheRun) {
    const RobotDescription r = demo(2);
    MasterOptions o = options(r, 3.0, true);
    o.on_loss = OnLoss::stop;
    test::VirtualArm arm(r, o);
    ASSERT_EQ(arm.start_up(), MasterPhase::running);
    ASSERT_TRUE(arm.run_cycles(100));
    arm.faults[0].unplugged = true;
    arm.run_until([&] { return arm.finished(); }, 1'000'000'000);
    EXPECT_EQ(arm.node->phase(), MasterPhase::done);
    EXPECT_EQ(arm.node->outcome().stop, StopKind::lost_a);
    EXPECT_TRUE(arm.node->events().empty());
    EXPECT_FALSE(arm.node->ended_held());
}

// The master's real-time thread allocates nothing from the hold on: the hold itself, the held
// cycles with their rediscovery, the spare's descriptor read and configuration, the resume.
// The one exception is the spare admission (its YAML parsed, compared with the lost module's,
// the baselines rebuilt): it is counted apart, in management_allocations(), and is all the
// recovery allocates. Counted as vdc-master counts: inside every call of the node.
TEST(Recovery, HoldAndResumeAllocateNothingOnTheRealTimeThreadButTheSpareAdmission) {
    for (Controller c : {Controller::vdc, Controller::pid}) {
        SCOPED_TRACE(to_string(c));
        const RobotDescription r = demo(3);
        MasterOptions o = options(r, 8.0, true);
        o.controller = c;
        o.verbose = true;  // every message the node has, formatted on this thread
        test::VirtualArm arm(r, o, c == Controller::vdc ? moduled::ControllerMode::vdc : moduled::ControllerMode::torque);
        ASSERT_EQ(arm.start_up(), MasterPhase::running);
        {  // the counter is live in this binary: the assertions below can fail
            rt::AllocationGuard probe;
            auto p = std::make_unique<int>(1);
            ASSERT_EQ(probe.allocations(), 1u);
        }
        rt::SpscRing<CycleRecord> ring(4096);
        arm.node->set_cycle_ring(&ring);
        ASSERT_TRUE(arm.run_cycles(500));
        (void)arm.node->take_messages();
        arm.count_every_call = true;

        // (a) Into the hold: m2 unplugged, lost after hold_cycles missed replies, every module STOPped.
        arm.faults[1].unplugged = true;
        ASSERT_TRUE(until_phase(arm, MasterPhase::held, o.hold_cycles + 3));
        EXPECT_EQ(arm.every_call_allocations, 0u);
        const auto hold = arm.node->take_messages();  // here, outside the counted calls
        ASSERT_FALSE(hold.empty());
        EXPECT_EQ(hold[0].rfind("holding the arm: module m2 (address 2) lost: no A reply for ", 0), 0u) << hold[0];
        ASSERT_EQ(arm.node->events().size(), 1u);
        EXPECT_EQ(arm.node->events()[0].module_name, "m2");

        // (b) Held: 2000 cycles (10 rediscovery windows, the present modules answering each).
        ASSERT_TRUE(arm.run_cycles(2000));
        EXPECT_EQ(arm.node->phase(), MasterPhase::held);
        EXPECT_EQ(arm.every_call_allocations, 0u);
        EXPECT_EQ(arm.node->management_allocations(), 0u);
        EXPECT_EQ(arm.request_resume(), 0u);  // refused while m2 is vacant: a message, no allocation
        EXPECT_EQ(arm.every_call_allocations, 0u);
        const auto refused = arm.node->take_messages();
        ASSERT_EQ(refused.size(), 1u);
        EXPECT_EQ(refused[0], "resume refused: position m2 (address 2) is vacant");

        // A spare with dynamics of its own: read, admitted (the counted exception), configured.
        ModuleDescriptor spare = r.modules[1];
        spare.distal_link.mass *= 1.05;
        arm.replace_module(1, spare, "SPARE-9", c == Controller::vdc ? moduled::ControllerMode::vdc
                                                                      : moduled::ControllerMode::torque);
        arm.faults[1].unplugged = false;
        ASSERT_TRUE(arm.run_until([&] { return arm.node->events().size() >= 2; }, 2'000'000'000));
        EXPECT_EQ(arm.node->events()[1].kind, RecoveryKind::replacement_accepted);
        EXPECT_EQ(arm.node->events()[1].serial_after, "SPARE-9");
        const std::uint64_t admission = arm.node->management_allocations();
        EXPECT_GT(admission, 0u);  // yaml-cpp's parse alone allocates
        EXPECT_EQ(arm.every_call_allocations, admission);

        // (c) The resume (--auto-resume) and 1000 cycles running again.
        ASSERT_TRUE(until_phase(arm, MasterPhase::running, 200));
        ASSERT_TRUE(arm.run_cycles(1000));
        EXPECT_EQ(arm.node->phase(), MasterPhase::running);
        EXPECT_EQ(arm.every_call_allocations - arm.node->management_allocations(), 0u);
        EXPECT_EQ(arm.node->management_allocations(), admission);
        const auto after = arm.node->take_messages();
        EXPECT_TRUE(std::any_of(after.begin(), after.end(), [](const std::string& m) {
            return m.rfind("arm resumed after ", 0) == 0 && m.ends_with(" cycles held; the trajectory restarts at the measured pose");
        }));
        EXPECT_TRUE(std::any_of(after.begin(), after.end(), [](const std::string& m) {
            return m == "module m2 (address 2) replaced: serial 'SN2' → 'SPARE-9'; configured into the session";
        }));
        ASSERT_EQ(arm.node->events().size(), 3u);
        EXPECT_EQ(arm.node->events()[2].kind, RecoveryKind::resumed);
        EXPECT_EQ(arm.node->events_dropped(), 0u);
        EXPECT_EQ(arm.node->messages_dropped(), 0u);
    }
}

// The real-time thread's texts: a message longer than its buffer is cut and marked, and the
// fault names are proto::fault_text's, bit by bit.
TEST(Recovery, FixedTextsAreCutVisiblyAndFaultNamesMatchTheProtocol) {
    FixedText<16> t;
    t.format("{} {}", "abcdefgh", 12345678);
    EXPECT_EQ(t, "abcdefgh 123...");  // 15 bytes: the last three say it was cut
    EXPECT_TRUE(t.truncated());
    FixedText<16> u("short");
    u.format(" {}", 7);
    EXPECT_EQ(u, "short 7");
    EXPECT_FALSE(u.truncated());
    for (unsigned i = 0; i < 32; ++i) EXPECT_EQ(fault_names(1u << i), proto::fault_text(1u << i)) << i;
    EXPECT_EQ(fault_names(0), proto::fault_text(0));
    EXPECT_EQ(fault_names(0xFFFu), proto::fault_text(0xFFFu));
    EXPECT_EQ(station_text(drv::Address{{0x02, 0x76, 0x64, 0x63, 0x00, 0x02}, 0}),
              drv::to_string(drv::Address{{0x02, 0x76, 0x64, 0x63, 0x00, 0x02}, 0}));
    EXPECT_EQ(station_text(drv::Address{{}, 3}), "CAN node 3");
}
