// ModuleNode driven in-process with frames from the protocol library's MASTER-side encoders
// and a fake JointHardware: no sockets, no clock (time is passed in).
#include <gtest/gtest.h>
#include <sodium.h>

#include <array>
#include <cmath>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "fake_joint.hpp"
#include "session_tagger.hpp"
#include "vdcbus/core/in_process_arm.hpp"
#include "vdcbus/module_daemon/descriptor_identity.hpp"
#include "vdcbus/module_daemon/module_node.hpp"
#include "vdcbus/module_daemon/node_recipe.hpp"
#include "vdcbus/protocol/crc32c.hpp"
#include "vdcbus/protocol/cyclic.hpp"
#include "vdcbus/protocol/management.hpp"
#include "vdcbus/robot/robot_file.hpp"
#include "vdcbus/rt/allocation_guard.hpp"

using namespace vdc;
using namespace vdc::moduled;
namespace p = vdc::proto;

namespace {

using test::FakeJoint;

using Frame = std::vector<std::uint8_t>;
Frame take(const std::array<std::uint8_t, 1600>& buf, const p::Encoded& e) {
    EXPECT_TRUE(e.ok()) << p::to_string(e.error);
    return Frame(buf.begin(), buf.begin() + static_cast<std::ptrdiff_t>(e.length));
}

// The master's side of the wire, built only from the protocol library's master encoders.
struct Master {
    p::ProtocolConfig cfg;
    std::uint16_t session = 0x5A5A;
    std::uint32_t cycle = 100;
    std::uint32_t rate_hz = 1000;
    std::array<std::uint8_t, 1600> buf{};

    p::MessageContext ctx() const { return {cycle, session, 2, {}}; }
    Frame discovery() { return take(buf, p::encode_discovery_request(buf, {cycle, 0, 1, {}}, cfg.profile)); }
    Frame descriptor_read(std::uint32_t offset, std::uint16_t len) {
        return take(buf, p::encode_descriptor_read_request(buf, {cycle, 0, 1, {}}, cfg.profile, 0, {offset, len}));
    }
    Frame configure(std::uint8_t address) {
        p::Configure c;
        c.address = address;
        c.profile = cfg.profile;
        c.session = session;
        c.cycle_rate_hz = rate_hz;
        c.scales = cfg.scales;
        return take(buf, p::encode_configure(buf, {cycle, 0, 1, {}}, cfg.profile, 0, c));
    }
    Frame command(p::StateCommandCode code, std::uint8_t address = 1) {
        return take(buf, p::encode_state_command(buf, ctx(), cfg.profile, address, code));
    }
    Frame a_request() { return take(buf, p::encode_a_request(buf, cfg, ctx(), 1, 1)); }
    Frame b(const CommB& v) { return take(buf, p::encode_b(buf, cfg, ctx(), 1, std::span<const CommB>(&v, 1))); }
    Frame d(double projection_torque) {
        CommD v{projection_torque};
        return take(buf, p::encode_d(buf, cfg, ctx(), 1, std::span<const CommD>(&v, 1)));
    }
    // What the ctc/pid baselines send: D carrying the joint torque τ_k.
    Frame d_joint_torque(double joint_torque) {
        const p::JointTorqueCommand v{joint_torque};
        return take(buf, p::encode_d_joint_torque(buf, cfg, ctx(), 1, std::span<const p::JointTorqueCommand>(&v, 1)));
    }
};

RobotDescription demo6() { return load_robot_file(std::string(VDCBUS_SOURCE_DIR) + "/robots/demo6.yaml"); }

struct Rig {
    RobotDescription robot = demo6();
    ModuleDescriptor desc = robot.modules[0];
    std::string text = descriptor_text(desc);
    FakeJoint joint;
    Master master;
    rt::SpscRing<TransitionRecord> log{64};
    std::array<ReplyFrame, kMaxRepliesPerCall> out{};
    std::unique_ptr<ModuleNode> node;
    std::int64_t now = 1'000'000'000;

    explicit Rig(ControllerMode mode = ControllerMode::vdc, p::Profile profile = p::Profile::full32,
                 unsigned watchdog = 3, ControlGains gains = ControlGains{}, std::uint8_t fixed_address = 0) {
        master.cfg.profile = profile;
        NodeIdentity id;
        id.name = p::fixed_text<32>(desc.name.c_str());
        id.serial = p::fixed_text<16>("SN-0001");
        id.descriptor_text = {reinterpret_cast<const std::uint8_t*>(text.data()), text.size()};
        id.descriptor_hash = descriptor_hash(text);
        NodeOptions o;
        o.controller = mode;
        o.watchdog_periods = watchdog;
        o.fixed_address = fixed_address;
        node = std::make_unique<ModuleNode>(desc, gains, id, o, joint, &log);
    }
    // From the rig's master (the station whose CONFIGURE the node accepts).
    std::size_t send(const Frame& f, bool unicast = false) {
        return node->handle(f, now, unicast, out, true).replies;
    }
    // The same bytes from another station on the bus (a rogue, or another master).
    std::size_t send_from_other(const Frame& f, bool unicast = false) {
        return node->handle(f, now, unicast, out, false).replies;
    }
    std::span<const std::uint8_t> reply(std::size_t i) const { return {out[i].bytes.data(), out[i].length}; }

    void bring_up() {
        ASSERT_EQ(send(master.discovery()), 1u);
        ASSERT_EQ(send(master.configure(1), true), 1u);
        ASSERT_EQ(node->state(), State::configured);
        ASSERT_EQ(send(master.command(p::StateCommandCode::enable)), 1u);
        ASSERT_EQ(node->state(), State::enabled);
    }
    // One period: A (reply), B (C reply in vdc mode), D. Returns the replies to B.
    std::size_t cycle(const CommB& b, double d) {
        ++master.cycle;
        now += 1'000'000;
        EXPECT_EQ(send(master.a_request()), 1u);
        const std::size_t c = send(master.b(b));
        EXPECT_EQ(send(master.d(d)), 0u);
        return c;
    }
};

p::StatusReport status_of(std::span<const std::uint8_t> m) {
    const auto s = p::decode_status_report(m);
    EXPECT_TRUE(s.ok()) << p::to_string(s.error);
    return s.value.body;
}

CommB some_b() {
    CommB b;
    b.velocity << 0.01, -0.02, 0.03, 0.1, -0.2, 0.3;
    b.required_velocity << 0.012, -0.018, 0.031, 0.12, -0.19, 0.33;
    b.required_joint_velocity = 0.45;
    b.gravity_up << 0.0, 0.0, 9.81;
    b.has_required_acceleration = true;
    b.required_acceleration << 0.1, 0.2, -0.1, 0.5, -0.4, 0.2;
    b.required_joint_acceleration = 0.3;
    return b;
}

}  // namespace

TEST(ModuleNode, DiscoveryReplyCarriesNameAndHash) {
    Rig r;
    ASSERT_EQ(r.send(r.master.discovery()), 1u);
    EXPECT_EQ(r.node->state(), State::discovered);
    const auto d = p::decode_discovery_reply(r.reply(0));
    ASSERT_TRUE(d.ok()) << p::to_string(d.error);
    EXPECT_EQ(std::string(d.value.body.name.data(), p::fixed_text_length(d.value.body.name)), "m1");
    EXPECT_EQ(std::string(d.value.body.serial.data(), p::fixed_text_length(d.value.body.serial)), "SN-0001");
    EXPECT_EQ(d.value.body.descriptor_length, r.text.size());
    EXPECT_EQ(d.value.body.state, p::ModuleState::unconfigured);
    EXPECT_EQ(d.value.header.address, p::kUnconfigured);
    // Independent hash of module_to_yaml(descriptor) with libsodium directly.
    ASSERT_GE(sodium_init(), 0);
    std::array<std::uint8_t, 32> expect{};
    const std::string yaml = module_to_yaml(r.desc);
    crypto_generichash(expect.data(), 32, reinterpret_cast<const unsigned char*>(yaml.data()), yaml.size(), nullptr, 0);
    EXPECT_EQ(d.value.body.descriptor_hash, expect);
}

// On CAN the node id is the module's address from power-on (its identifiers carry it before any
// CONFIGURE): discovery answers as it, a CONFIGURE naming another address is refused with a
// report (the module stays unconfigured at its node id), one naming it is accepted.
TEST(ModuleNode, OnCanTheNodeIdIsTheAddressFromPowerOn) {
    Rig r(ControllerMode::vdc, p::Profile::full32, 3, ControlGains{}, 1);
    EXPECT_EQ(r.node->address(), 1);
    ASSERT_EQ(r.send(r.master.discovery()), 1u);
    const auto d = p::decode_discovery_reply(r.reply(0));
    ASSERT_TRUE(d.ok());
    EXPECT_EQ(d.value.header.address, 1);
    EXPECT_EQ(d.value.body.state, p::ModuleState::unconfigured);
    ASSERT_EQ(r.send(r.master.configure(2), true), 1u);
    EXPECT_EQ(status_of(r.reply(0)).result, p::ReportResult::rejected_invalid);
    EXPECT_EQ(r.node->address(), 1);
    EXPECT_EQ(r.node->session(), 0);
    EXPECT_EQ(r.node->counters().management_rejected, 1u);
    ASSERT_EQ(r.send(r.master.configure(1), true), 1u);
    EXPECT_EQ(status_of(r.reply(0)).result, p::ReportResult::accepted);
    EXPECT_EQ(r.node->state(), State::configured);
    EXPECT_EQ(r.node->session(), r.master.session);
}

TEST(ModuleNode, DescriptorReadReassemblesTheDescriptor) {
    Rig r;
    std::string got;
    std::uint32_t total = 0;
    do {
        ASSERT_EQ(r.send(r.master.descriptor_read(static_cast<std::uint32_t>(got.size()), 100), true), 1u);
        const auto d = p::decode_descriptor_read_reply(r.reply(0));
        ASSERT_TRUE(d.ok()) << p::to_string(d.error);
        ASSERT_EQ(d.value.body.offset, got.size());
        total = d.value.body.total_length;
        got.append(reinterpret_cast<const char*>(d.value.body.chunk.data()), d.value.body.chunk.size());
    } while (got.size() < total);
    EXPECT_EQ(got, module_to_yaml(r.desc));
    const ModuleDescriptor back = parse_module_yaml(got, "descriptor read");
    EXPECT_EQ(back.name, r.desc.name);
    EXPECT_EQ(back.limits.torque, r.desc.limits.torque);
    // A descriptor read to the group is not for one module: ignored.
    EXPECT_EQ(r.send(r.master.descriptor_read(0, 100), false), 0u);
}

// The joint driver learns the cycle's period at configuration (a CAN drive times its SYNC to
// it), again at a new configuration with another rate, and a wish of the driver to be polled
// (its scheduled SYNC) is the node's next deadline when it comes before the watchdog's.
TEST(ModuleNode, JointLearnsThePeriodAndItsPollWishIsADeadline) {
    Rig r(ControllerMode::vdc, p::Profile::full32, 50);
    ASSERT_EQ(r.send(r.master.discovery()), 1u);
    EXPECT_EQ(r.joint.period_ns, 0);
    ASSERT_EQ(r.send(r.master.configure(1), true), 1u);
    EXPECT_EQ(r.joint.period_ns, 1'000'000);
    r.master.rate_hz = 250;
    ASSERT_EQ(r.send(r.master.configure(1), true), 1u);
    EXPECT_EQ(r.joint.period_ns, 4'000'000);
    ASSERT_EQ(r.send(r.master.command(p::StateCommandCode::enable)), 1u);
    const std::int64_t watchdog = r.node->next_deadline_ns();
    ASSERT_NE(watchdog, std::numeric_limits<std::int64_t>::max());
    r.joint.poll_at = watchdog - 3'000'000;
    EXPECT_EQ(r.node->next_deadline_ns(), watchdog - 3'000'000);
    r.joint.poll_at = watchdog + 1;
    EXPECT_EQ(r.node->next_deadline_ns(), watchdog);
}

TEST(ModuleNode, ConfigureEnableAndNoTorqueBeforeEnabled) {
    Rig r(ControllerMode::torque);
    // Unconfigured: cyclic traffic is ignored.
    EXPECT_EQ(r.send(r.master.a_request()), 0u);
    // CONFIGURE to the group is refused silently; unicast is accepted with a STATUS_REPORT.
    EXPECT_EQ(r.send(r.master.configure(1), false), 0u);
    EXPECT_EQ(r.node->state(), State::boot);
    ASSERT_EQ(r.send(r.master.configure(1), true), 1u);
    auto s = status_of(r.reply(0));
    EXPECT_EQ(s.reason, p::ReportReason::configure_reply);
    EXPECT_EQ(s.result, p::ReportResult::accepted);
    EXPECT_EQ(s.state, p::ModuleState::configured);
    EXPECT_EQ(r.node->address(), 1);
    EXPECT_EQ(r.node->session(), r.master.session);
    EXPECT_EQ(r.node->period_ns(), 1'000'000);

    // Configured, not enabled: A is answered, D gives no torque.
    ASSERT_EQ(r.send(r.master.a_request()), 1u);
    EXPECT_EQ(r.send(r.master.d(2.0)), 0u);
    EXPECT_EQ(r.joint.commands, 0);
    EXPECT_FALSE(r.joint.enabled);
    EXPECT_TRUE(r.joint.brake);

    ASSERT_EQ(r.send(r.master.command(p::StateCommandCode::enable)), 1u);
    s = status_of(r.reply(0));
    EXPECT_EQ(s.reason, p::ReportReason::state_command_reply);
    EXPECT_EQ(s.result, p::ReportResult::accepted);
    EXPECT_EQ(s.state, p::ModuleState::enabled);
    EXPECT_TRUE(r.joint.enabled);
    EXPECT_TRUE(r.joint.brake);  // held until the first torque: with none yet it would move under gravity
    // CONFIGURE while enabled: refused, state kept.
    ASSERT_EQ(r.send(r.master.configure(2), true), 1u);
    EXPECT_EQ(status_of(r.reply(0)).result, p::ReportResult::rejected_state);
    EXPECT_EQ(r.node->address(), 1);

    // Now a cycle commands D's value (torque mode).
    ++r.master.cycle;
    ASSERT_EQ(r.send(r.master.a_request()), 1u);
    EXPECT_EQ(r.send(r.master.d(2.5)), 0u);
    EXPECT_EQ(r.joint.commands, 1);
    EXPECT_FLOAT_EQ(r.joint.torque, 2.5f);  // full32 carries D as float32
    EXPECT_FALSE(r.joint.brake);            // released with the first torque

    // Stop: back to configured, torque off, brake on.
    ASSERT_EQ(r.send(r.master.command(p::StateCommandCode::stop, p::kBroadcast)), 1u);
    EXPECT_EQ(r.node->state(), State::configured);
    EXPECT_FALSE(r.joint.enabled);
    EXPECT_TRUE(r.joint.brake);

    // Every transition went through the ring.
    std::vector<TransitionRecord> recs;
    TransitionRecord t;
    while (r.log.pop(t)) recs.push_back(t);
    ASSERT_GE(recs.size(), 4u);
    EXPECT_EQ(recs[0].to, State::configured);  // boot → configured
    EXPECT_EQ(recs[1].to, State::enabled);
    EXPECT_EQ(recs[2].result, p::ReportResult::rejected_state);  // the refused CONFIGURE
    EXPECT_EQ(recs.back().to, State::configured);
}

// One A/B/D cycle of a single-module arm gives what vdc::run_cycle gives.
TEST(ModuleNode, FullCycleMatchesInProcessArmFull32) {
    Rig r;
    r.bring_up();
    const double q = 0.3, qd = 0.4;
    r.joint.reading = {q, qd, true, 7};
    // Small tracking error: τ stays inside ±limits.torque, so no clamp hides a difference.
    const std::array<JointSetpoint, 1> desired{JointSetpoint{0.31, 0.4, 0.1}};
    const double dt = 1e-3;
    InProcessArm arm = make_in_process_arm(std::span<const ModuleDescriptor>(&r.desc, 1), r.robot.gravity,
                                           r.robot.base_mount, ControlGains{}, dt);
    std::array<double, 1> tau_ref{};
    const std::array<double, 1> qs{q}, qds{qd};
    run_cycle(arm, qs, qds, desired, true, dt, tau_ref);

    ++r.master.cycle;
    ASSERT_EQ(r.send(r.master.a_request()), 1u);
    const auto a = p::decode_a_reply(r.reply(0), r.master.cfg);
    ASSERT_TRUE(a.ok());
    EXPECT_FLOAT_EQ(static_cast<float>(a.value.value.joint_position), static_cast<float>(q));
    EXPECT_FLOAT_EQ(static_cast<float>(a.value.value.joint_velocity), static_cast<float>(qd));
    EXPECT_EQ(a.value.status & p::kPkgEnabled, p::kPkgEnabled);

    const Frame bframe = r.master.b(arm.b[0]);
    ASSERT_EQ(r.send(bframe), 1u);
    const auto c = p::decode_c_reply(r.reply(0), r.master.cfg);
    ASSERT_TRUE(c.ok());
    const Frame dframe = r.master.d(arm.d[0].projection_torque);
    EXPECT_EQ(r.send(dframe), 0u);
    ASSERT_EQ(r.joint.commands, 1);

    // Exact: the core functions on the values the wire delivered (float32-rounded B, D).
    ModuleModel model = make_module_model(r.desc, ControlGains{});
    ModuleData data = make_module_data(model, dt);
    const CommB b_wire = p::decode_b_for(bframe, r.master.cfg, 1).value.value;
    const CommD d_wire = p::decode_d_for(dframe, r.master.cfg, 1).value.value;
    const CommC c_exact = required_net_force(model, data, q, qd, b_wire, dt);
    const double tau_exact = joint_control_torque(model, data, d_wire, dt);
    EXPECT_DOUBLE_EQ(r.joint.torque, tau_exact);
    for (int i = 0; i < 6; ++i)
        EXPECT_FLOAT_EQ(static_cast<float>(c.value.value.required_net_force[i]),
                        static_cast<float>(c_exact.required_net_force[i]));

    // Against run_cycle: full32 rounds each of the 23 B values and D to float32 (relative
    // 2^-24 ≈ 6e-8). τ is a sum of terms no larger than ~100 N·m (gains × velocities,
    // Y·θ), so the difference is bounded by ~100 · 23 · 6e-8 ≈ 1.4e-4 N·m; 2e-4 allows that.
    EXPECT_NEAR(r.joint.torque, tau_ref[0], 2e-4);
    EXPECT_GT(std::abs(tau_ref[0]), 0.1);  // a non-trivial torque, so the comparison means something
    EXPECT_LT(std::abs(tau_ref[0]), r.desc.limits.torque);
    EXPECT_EQ(r.node->counters().torque_clamped, 0u);
}

TEST(ModuleNode, FullCycleCompact16MatchesCoreOnWireValues) {
    Rig r(ControllerMode::vdc, p::Profile::compact16);
    r.bring_up();
    const double q = -0.2, qd = 0.25;
    r.joint.reading = {q, qd, true, 3};
    const double dt = 1e-3;
    const std::array<JointSetpoint, 1> desired{JointSetpoint{-0.18, 0.3, 0.0}};
    InProcessArm arm = make_in_process_arm(std::span<const ModuleDescriptor>(&r.desc, 1), r.robot.gravity,
                                           r.robot.base_mount, ControlGains{}, dt);
    std::array<double, 1> tau_ref{};
    const std::array<double, 1> qs{q}, qds{qd};
    run_cycle(arm, qs, qds, desired, false, dt, tau_ref);  // compact16: accelerations re-created

    ++r.master.cycle;
    ASSERT_EQ(r.send(r.master.a_request()), 1u);
    const Frame bframe = r.master.b(arm.b[0]);
    ASSERT_EQ(r.send(bframe), 1u);
    const Frame dframe = r.master.d(arm.d[0].projection_torque);
    EXPECT_EQ(r.send(dframe), 0u);
    ASSERT_EQ(r.joint.commands, 1);

    ModuleModel model = make_module_model(r.desc, ControlGains{});
    ModuleData data = make_module_data(model, dt);
    const CommB b_wire = p::decode_b_for(bframe, r.master.cfg, 1).value.value;
    EXPECT_FALSE(b_wire.has_required_acceleration);
    required_net_force(model, data, q, qd, b_wire, dt);
    const double tau_exact = joint_control_torque(model, data, p::decode_d_for(dframe, r.master.cfg, 1).value.value, dt);
    EXPECT_DOUBLE_EQ(r.joint.torque, tau_exact);
    // Against run_cycle: D is within step/2 = 1.5e-3 N·m; q̇_kr within 1.2e-4 rad/s enters
    // through k_k = 10 (1.2e-3 N·m); V, V_r (≤ 1.2e-4 per component) through K_B,K_T ≤ 50
    // and lever arms ≤ 0.2 m (≤ 1.2e-3 N·m each, a few components). 1e-2 N·m bounds the sum.
    EXPECT_NEAR(r.joint.torque, tau_ref[0], 1e-2);
    EXPECT_GT(std::abs(tau_ref[0]), 0.1);
    EXPECT_EQ(r.node->counters().torque_clamped, 0u);
}

TEST(ModuleNode, WatchdogFiresAfterExactlyNPeriodsWithoutD) {
    const unsigned n = 3;
    Rig r(ControllerMode::vdc, p::Profile::full32, n);
    r.bring_up();
    r.cycle(some_b(), 0.1);
    ASSERT_EQ(r.joint.commands, 1);
    const std::int64_t last_d = r.now;
    EXPECT_EQ(r.node->next_deadline_ns(), last_d + n * 1'000'000);
    // One ns before N periods: nothing.
    EXPECT_EQ(r.node->tick(last_d + n * 1'000'000 - 1, r.out), 0u);
    EXPECT_EQ(r.node->state(), State::enabled);
    // At N periods: fault, torque off, brake on, one STATUS_REPORT to the master.
    ASSERT_EQ(r.node->tick(last_d + n * 1'000'000, r.out), 1u);
    EXPECT_FALSE(r.out[0].to_sender);
    const auto s = status_of(r.reply(0));
    EXPECT_EQ(s.reason, p::ReportReason::fault_raised);
    EXPECT_EQ(s.state, p::ModuleState::fault);
    EXPECT_NE(s.fault_bits & p::fault::cycle_watchdog, 0u);
    EXPECT_EQ(r.node->state(), State::fault);
    EXPECT_FALSE(r.joint.enabled);
    EXPECT_TRUE(r.joint.brake);
    EXPECT_EQ(r.joint.torque, 0.0);
    EXPECT_EQ(r.node->counters().watchdog_trips, 1u);
    // A late D does not bring torque back.
    const int before = r.joint.commands;
    EXPECT_EQ(r.send(r.master.d(0.1)), 0u);
    EXPECT_EQ(r.joint.commands, before);
}

TEST(ModuleNode, WatchdogArmedAtEnable) {
    Rig r(ControllerMode::torque, p::Profile::full32, 5);
    r.bring_up();
    EXPECT_EQ(r.node->tick(r.now + 5 * 1'000'000 - 1, r.out), 0u);
    EXPECT_EQ(r.node->tick(r.now + 5 * 1'000'000, r.out), 1u);
    EXPECT_EQ(r.node->state(), State::fault);
}

TEST(ModuleNode, TorqueClampedToDescriptorLimit) {
    Rig r(ControllerMode::torque);
    r.bring_up();
    const double lim = r.desc.limits.torque;
    r.cycle(some_b(), 50.0);
    EXPECT_DOUBLE_EQ(r.joint.torque, lim);
    r.cycle(some_b(), -50.0);
    EXPECT_DOUBLE_EQ(r.joint.torque, -lim);
    r.cycle(some_b(), 0.5 * lim);
    EXPECT_DOUBLE_EQ(r.joint.torque, static_cast<double>(static_cast<float>(0.5 * lim)));
    EXPECT_EQ(r.node->counters().torque_clamped, 2u);
    EXPECT_EQ(r.node->counters().b_ignored_torque_mode, 3u);  // torque mode: no C reply
}

TEST(ModuleNode, WrongSessionAndStaleCycleIgnored) {
    Rig r;
    r.bring_up();
    ++r.master.cycle;
    ASSERT_EQ(r.send(r.master.a_request()), 1u);
    const std::uint16_t good = r.master.session;
    r.master.session = good + 1;
    EXPECT_EQ(r.send(r.master.b(some_b())), 0u);
    EXPECT_EQ(r.send(r.master.d(1.0)), 0u);
    EXPECT_EQ(r.node->counters().wrong_session, 2u);
    r.master.session = good;
    // Stale: B and D of the previous cycle.
    --r.master.cycle;
    EXPECT_EQ(r.send(r.master.b(some_b())), 0u);
    EXPECT_EQ(r.send(r.master.d(1.0)), 0u);
    EXPECT_EQ(r.node->counters().stale_cycle, 2u);
    EXPECT_EQ(r.joint.commands, 0);
    // The right cycle works, once: a repeated B/D is stale too.
    ++r.master.cycle;
    EXPECT_EQ(r.send(r.master.b(some_b())), 1u);
    EXPECT_EQ(r.send(r.master.b(some_b())), 0u);
    EXPECT_EQ(r.send(r.master.d(1.0)), 0u);
    EXPECT_EQ(r.send(r.master.d(1.0)), 0u);
    EXPECT_EQ(r.joint.commands, 1);
    EXPECT_EQ(r.node->counters().stale_cycle, 4u);
    // A corrupted frame is counted as a CRC error.
    Frame bad = r.master.a_request();
    bad[5] ^= 0x40;
    EXPECT_EQ(r.send(bad), 0u);
    EXPECT_EQ(r.node->counters().crc_errors, 1u);
}

TEST(ModuleNode, FaultResetConfigured) {
    Rig r(ControllerMode::torque);
    r.bring_up();
    ASSERT_EQ(r.node->tick(r.now + 10'000'000, r.out), 1u);
    ASSERT_EQ(r.node->state(), State::fault);
    // Enable is refused in fault.
    ASSERT_EQ(r.send(r.master.command(p::StateCommandCode::enable)), 1u);
    EXPECT_EQ(status_of(r.reply(0)).result, p::ReportResult::rejected_state);
    // A reset from another session is ignored.
    r.master.session ^= 0x0F0F;
    EXPECT_EQ(r.send(r.master.command(p::StateCommandCode::reset)), 0u);
    r.master.session ^= 0x0F0F;
    EXPECT_EQ(r.node->state(), State::fault);
    ASSERT_EQ(r.send(r.master.command(p::StateCommandCode::reset)), 1u);
    const auto s = status_of(r.reply(0));
    EXPECT_EQ(s.result, p::ReportResult::accepted);
    EXPECT_EQ(s.state, p::ModuleState::configured);
    EXPECT_EQ(s.fault_bits, 0u);
    EXPECT_EQ(r.node->state(), State::configured);
    ASSERT_EQ(r.send(r.master.command(p::StateCommandCode::enable)), 1u);
    EXPECT_EQ(r.node->state(), State::enabled);
}

// Takeover by a restarted master: a RESET of a new session is accepted only in fault, only
// unicast and only from the MAC of the master that configured the node.
TEST(ModuleNode, TakeoverResetNeedsFaultUnicastAndTheMastersMac) {
    Rig r(ControllerMode::torque);
    r.bring_up();
    r.master.session ^= 0x0F0F;  // the new master's session
    // Enabled: refused whatever the source (the old master may still be alive).
    EXPECT_EQ(r.node->handle(r.master.command(p::StateCommandCode::reset), r.now, true, r.out, true).replies, 0u);
    EXPECT_EQ(r.node->state(), State::enabled);
    ASSERT_EQ(r.node->tick(r.now + 10'000'000, r.out), 1u);  // the watchdog: fault
    ASSERT_EQ(r.node->state(), State::fault);
    const auto wrong_before = r.node->counters().wrong_session;
    const auto foreign_before = r.node->counters().foreign_source;
    // From another MAC, or to the group: ignored.
    EXPECT_EQ(r.node->handle(r.master.command(p::StateCommandCode::reset), r.now, true, r.out, false).replies, 0u);
    EXPECT_EQ(r.node->handle(r.master.command(p::StateCommandCode::reset), r.now, false, r.out, true).replies, 0u);
    EXPECT_EQ(r.node->counters().foreign_source, foreign_before + 1);
    EXPECT_EQ(r.node->counters().wrong_session, wrong_before + 1);
    EXPECT_EQ(r.node->state(), State::fault);
    // Unicast from the master's MAC: accepted; the new master then configures its session.
    ASSERT_EQ(r.node->handle(r.master.command(p::StateCommandCode::reset), r.now, true, r.out, true).replies, 1u);
    EXPECT_EQ(status_of(r.reply(0)).result, p::ReportResult::accepted);
    EXPECT_EQ(r.node->state(), State::configured);
    // Still the old session until CONFIGURE: an ENABLE of the new one is ignored.
    EXPECT_EQ(r.send(r.master.command(p::StateCommandCode::enable)), 0u);
    ASSERT_EQ(r.send(r.master.configure(1), true), 1u);
    EXPECT_EQ(r.node->session(), r.master.session);
    ASSERT_EQ(r.send(r.master.command(p::StateCommandCode::enable)), 1u);
    EXPECT_EQ(r.node->state(), State::enabled);
}

// The black channel's rules, without keys: within a configuration the A cycle only moves
// forward and by at most the watchdog's periods; a replayed cycle (an old A, B, D again), a
// repeated A and a far-future one are refused and move nothing, and the next real cycle runs.
TEST(ModuleNode, ReplayedAndFarFutureCyclesAreRefused) {
    Rig r(ControllerMode::torque, p::Profile::full32, 50);
    r.bring_up();
    ++r.master.cycle;
    ASSERT_EQ(r.send(r.master.a_request()), 1u);
    const Frame old_a = r.master.a_request(), old_d = r.master.d(3.0);
    EXPECT_EQ(r.send(old_d), 0u);
    EXPECT_EQ(r.joint.commands, 1);
    r.master.cycle += 5;
    ASSERT_EQ(r.send(r.master.a_request()), 1u);
    EXPECT_EQ(r.send(r.master.d(1.0)), 0u);
    EXPECT_EQ(r.joint.commands, 2);
    // The replay: the old A is not newer, so its D finds no open cycle of its number.
    EXPECT_EQ(r.send(old_a), 0u);
    EXPECT_EQ(r.send(old_d), 0u);
    EXPECT_EQ(r.joint.commands, 2);
    EXPECT_FLOAT_EQ(r.joint.torque, 1.0f);
    // The same A again, and one 51 cycles ahead (the watchdog is 50 periods): refused.
    EXPECT_EQ(r.send(r.master.a_request()), 0u);
    const std::uint32_t now_cycle = r.master.cycle;
    r.master.cycle = now_cycle + 51;
    EXPECT_EQ(r.send(r.master.a_request()), 0u);
    EXPECT_EQ(r.send(r.master.d(2.0)), 0u);
    EXPECT_EQ(r.joint.commands, 2);
    EXPECT_EQ(r.node->counters().cycle_not_newer, 2u);
    EXPECT_EQ(r.node->counters().cycle_beyond_window, 1u);
    // The real next cycle (50 ahead is still inside) runs as if nothing had come.
    r.master.cycle = now_cycle + 50;
    ASSERT_EQ(r.send(r.master.a_request()), 1u);
    EXPECT_EQ(r.send(r.master.d(0.5)), 0u);
    EXPECT_EQ(r.joint.commands, 3);
    // A new configuration starts its own count: an older cycle is fine after CONFIGURE.
    ASSERT_EQ(r.send(r.master.command(p::StateCommandCode::stop, p::kBroadcast)), 1u);
    ASSERT_EQ(r.send(r.master.configure(1), true), 1u);
    r.master.cycle = 7;
    EXPECT_EQ(r.send(r.master.a_request()), 1u);
}

// Ownership, without keys: once configured, the node takes commands only from the station
// whose CONFIGURE it accepted. Another station's D, broadcast STOP, and RESET with the right
// session id (read off the wire) are dropped and counted; its CONFIGURE is refused while the
// session owns the node, and accepted once the owner has STOPped it.
TEST(ModuleNode, CommandsComeOnlyFromTheOwningMaster) {
    Rig r(ControllerMode::torque, p::Profile::full32, 50);
    r.bring_up();
    ++r.master.cycle;
    ASSERT_EQ(r.send(r.master.a_request()), 1u);
    EXPECT_EQ(r.send_from_other(r.master.d(9.0)), 0u);  // a forged D for this cycle, sent first
    EXPECT_EQ(r.joint.commands, 0);
    EXPECT_EQ(r.send(r.master.d(1.0)), 0u);  // the master's own D still acts
    EXPECT_EQ(r.joint.commands, 1);
    EXPECT_FLOAT_EQ(r.joint.torque, 1.0f);
    EXPECT_EQ(r.send_from_other(r.master.command(p::StateCommandCode::stop, p::kBroadcast)), 0u);
    EXPECT_EQ(r.node->state(), State::enabled);
    ++r.master.cycle;
    EXPECT_EQ(r.send_from_other(r.master.a_request()), 0u);
    EXPECT_EQ(r.node->counters().foreign_source, 3u);
    // Takeover attempt while configured: STOP by the owner first, CONFIGURE from another.
    Master rogue = r.master;
    rogue.session = 0x0BAD;
    ASSERT_EQ(r.node->tick(r.now + 100'000'000, r.out), 1u);  // the owner is silent: watchdog, fault
    ASSERT_EQ(r.node->state(), State::fault);
    EXPECT_EQ(r.send_from_other(r.master.command(p::StateCommandCode::reset), true), 0u);  // RESET with the session id
    EXPECT_EQ(r.node->state(), State::fault);
    EXPECT_EQ(r.node->counters().foreign_source, 4u);
    // The owner's RESET (back to configured, still its session), then its CONFIGURE: owned again.
    ASSERT_EQ(r.send(r.master.command(p::StateCommandCode::reset), true), 1u);
    ASSERT_EQ(r.send(r.master.configure(1), true), 1u);
    ASSERT_EQ(r.send_from_other(rogue.configure(1), true), 1u);
    EXPECT_EQ(status_of(r.reply(0)).result, p::ReportResult::rejected_state);
    EXPECT_EQ(r.node->session(), r.master.session);
    EXPECT_EQ(r.node->counters().configure_refused_owned, 1u);
    // The owner STOPs: its session ends, and another master may now configure the node.
    ASSERT_EQ(r.send(r.master.command(p::StateCommandCode::stop, p::kBroadcast)), 1u);
    ASSERT_EQ(r.send_from_other(rogue.configure(1), true), 1u);
    EXPECT_EQ(status_of(r.reply(0)).result, p::ReportResult::accepted);
    EXPECT_EQ(r.node->session(), rogue.session);
}

TEST(ModuleNode, PositionLimitAndJointFaultRaiseFault) {
    Rig r(ControllerMode::torque);
    r.bring_up();
    r.joint.reading.position = r.desc.limits.position_max + 0.01;
    ++r.master.cycle;
    ASSERT_EQ(r.send(r.master.a_request()), 2u);  // A_REPLY, then the fault report
    EXPECT_NE(status_of(r.reply(1)).fault_bits & fault::position_limit, 0u);
    EXPECT_EQ(r.node->state(), State::fault);
    EXPECT_FALSE(r.joint.enabled);

    Rig h(ControllerMode::torque);
    h.bring_up();
    h.joint.persistent = drv::fault::over_current;
    ASSERT_EQ(h.node->tick(h.now, h.out), 1u);
    EXPECT_NE(status_of(h.reply(0)).fault_bits & p::fault::over_current, 0u);
    EXPECT_EQ(h.node->state(), State::fault);
    // The cause persists: reset is refused.
    ASSERT_EQ(h.send(h.master.command(p::StateCommandCode::reset)), 1u);
    EXPECT_EQ(h.node->state(), State::fault);
}

TEST(ModuleNode, VelocityDifferentiatedWhenHardwareHasNone) {
    Rig r;
    r.bring_up();
    r.joint.reading.has_velocity = false;
    // A ramp q = 0.2 t: the filtered difference quotient converges to 0.2 rad/s.
    for (int k = 0; k < 200; ++k) {
        r.joint.reading.position = 0.2 * k * 1e-3;
        r.cycle(some_b(), 0.0);
    }
    // Critically damped 100 Hz low-pass: after 200 ms the lag transient is e^{-2π·100·0.2}-small.
    EXPECT_NEAR(r.node->diagnostics().joint_velocity, 0.2, 1e-9);
}

TEST(ModuleNode, CycleAllocatesNothingAfterStartUp) {
    ControlGains g;
    g.adaptation = true;
    g.link_update_gain = 1e-3;
    g.joint_update_gain = 1e-3;
    Rig r(ControllerMode::vdc, p::Profile::compact16, 3, g);
    r.bring_up();
    const CommB b = [] {
        CommB v = some_b();
        v.has_required_acceleration = false;
        return v;
    }();
    std::vector<Frame> frames;
    frames.reserve(3000);
    for (int k = 0; k < 1000; ++k) {
        ++r.master.cycle;
        frames.push_back(r.master.a_request());
        frames.push_back(r.master.b(b));
        frames.push_back(r.master.d(0.2));
    }
    std::size_t replies = 0;
    rt::AllocationGuard guard;
    for (int k = 0; k < 1000; ++k) {
        r.now += 1'000'000;
        for (int j = 0; j < 3; ++j)
            replies += r.node->handle(frames[static_cast<std::size_t>(3 * k + j)], r.now, false, r.out, true).replies;
        replies += r.node->tick(r.now, r.out);
    }
    EXPECT_EQ(guard.allocations(), 0u);
    EXPECT_EQ(replies, 2000u);  // A and C replies, no faults
    EXPECT_EQ(r.joint.commands, 1000);
    EXPECT_EQ(r.node->state(), State::enabled);
}

// handle() computes each received frame's CRC once: decode_message, then the view decoders.
// Counted with the protocol library's per-thread CRC counter; every reply the node seals costs
// one more CRC (its own), so a frame costs exactly 1 + replies.
TEST(ModuleNode, EachReceivedFrameCrcComputedOnce) {
    Rig r(ControllerMode::vdc, p::Profile::compact16);
    const auto crcs = [&](const Frame& f, bool unicast, std::size_t want_replies) {
        const std::uint64_t before = p::detail::crc32c_calls_on_this_thread();
        EXPECT_EQ(r.send(f, unicast), want_replies);
        return p::detail::crc32c_calls_on_this_thread() - before;
    };
    const Frame discovery = r.master.discovery();
    const Frame read = r.master.descriptor_read(0, 100);
    const Frame configure = r.master.configure(1);
    const Frame enable = r.master.command(p::StateCommandCode::enable);
    EXPECT_EQ(crcs(discovery, false, 1), 2u);
    EXPECT_EQ(crcs(read, true, 1), 2u);
    EXPECT_EQ(crcs(configure, true, 1), 2u);
    EXPECT_EQ(crcs(enable, false, 1), 2u);
    for (int k = 0; k < 3; ++k) {
        ++r.master.cycle;
        r.now += 1'000'000;
        const Frame a = r.master.a_request();
        const Frame b = r.master.b(some_b());
        const Frame d = r.master.d(0.2);
        EXPECT_EQ(crcs(a, false, 1), 2u);  // A_REQUEST checked once + the A_REPLY sealed
        EXPECT_EQ(crcs(b, false, 1), 2u);  // B checked once + the C_REPLY sealed
        EXPECT_EQ(crcs(d, false, 0), 1u);  // D checked once, no reply
    }
    EXPECT_EQ(r.joint.commands, 3);
    // A frame for other modules and a corrupted one: one CRC each, nothing else.
    std::array<CommB, 2> others{some_b(), some_b()};
    const Frame b_others = take(r.master.buf, p::encode_b(r.master.buf, r.master.cfg, r.master.ctx(), 2, others));
    EXPECT_EQ(crcs(b_others, false, 0), 1u);
    EXPECT_EQ(r.node->counters().not_addressed, 1u);
    Frame bad = r.master.d(0.2);
    bad[bad.size() - 1] ^= 0x01;
    EXPECT_EQ(crcs(bad, false, 0), 1u);
    EXPECT_EQ(r.node->counters().crc_errors, 1u);
}

// Torque mode takes the baselines' JointTorqueCommand from D and applies it (after the limit).
TEST(ModuleNode, TorqueModeAppliesJointTorqueCommand) {
    for (const p::Profile profile : {p::Profile::compact16, p::Profile::full32}) {
        Rig r(ControllerMode::torque, profile);
        r.bring_up();
        ++r.master.cycle;
        r.now += 1'000'000;
        ASSERT_EQ(r.send(r.master.a_request()), 1u);
        const Frame d = r.master.d_joint_torque(3.3);
        EXPECT_EQ(d, r.master.d(3.3));  // the same bytes as a VDC D with D_k = 3.3
        const double on_wire = p::decode_d_joint_torque_for(d, r.master.cfg, 1).value.value.joint_torque;
        EXPECT_NEAR(on_wire, 3.3, profile == p::Profile::compact16 ? 100.0 / 32767 / 2 : 3.3 * 0x1p-24);
        EXPECT_EQ(r.send(d), 0u);
        EXPECT_EQ(r.joint.commands, 1);
        EXPECT_EQ(r.joint.torque, on_wire);
        EXPECT_EQ(r.node->diagnostics().last_torque, on_wire);
        EXPECT_EQ(r.node->counters().torque_commands, 1u);
        // Beyond the descriptor's limit: clamped like any torque.
        ++r.master.cycle;
        r.now += 1'000'000;
        ASSERT_EQ(r.send(r.master.a_request()), 1u);
        EXPECT_EQ(r.send(r.master.d_joint_torque(-80.0)), 0u);
        EXPECT_EQ(r.joint.torque, -r.desc.limits.torque);
        EXPECT_EQ(r.node->counters().torque_clamped, 1u);
    }
}

// ENABLE after STOP (the master resuming an arm after a hold): everything that runs from cycle
// to cycle starts again from the current measurement, so the first torque has no kick from
// the state before the hold. compact16 with a position-only joint uses both re-creations
// (q̇_k from q_k, d/dt V_r and q̈_kr from B), so stale history of either shows in τ.
TEST(ModuleNode, ReEnableAfterStopFirstTorqueAsAFreshNode) {
    const auto b_at = [](int k) {
        CommB b = some_b();
        b.has_required_acceleration = false;
        b.required_velocity *= 1.0 + 0.01 * k;
        b.velocity *= 1.0 + 0.008 * k;
        b.required_joint_velocity = 0.2 + 0.004 * k;
        return b;
    };
    Rig r(ControllerMode::vdc, p::Profile::compact16, 50);
    r.bring_up();
    r.joint.reading.has_velocity = false;
    for (int k = 0; k < 30; ++k) {
        r.joint.reading.position = 0.3 + 0.002 * k;
        ASSERT_EQ(r.cycle(b_at(k), 0.01 * k), 1u);
    }
    ASSERT_EQ(r.joint.commands, 30);
    ASSERT_EQ(r.send(r.master.command(p::StateCommandCode::stop)), 1u);
    ASSERT_EQ(r.node->state(), State::configured);
    EXPECT_EQ(r.node->diagnostics().last_torque, 0.0);
    EXPECT_EQ(r.node->next_deadline_ns(), std::numeric_limits<std::int64_t>::max());
    // The hold: the master keeps polling A while the joint is moved (by hand, or it sagged).
    for (int k = 0; k < 5; ++k) {
        r.joint.reading.position = 0.5 + 0.04 * k;
        ++r.master.cycle;
        r.now += 1'000'000;
        ASSERT_EQ(r.send(r.master.a_request()), 1u);
    }
    r.joint.reading.position = 0.7;
    r.now += 40'000'000;  // the hold outlasts the watchdog: only ENABLE's time may count
    ASSERT_EQ(r.send(r.master.command(p::StateCommandCode::enable)), 1u);
    ASSERT_EQ(r.node->state(), State::enabled);
    EXPECT_EQ(r.node->next_deadline_ns(), r.now + 50 * 1'000'000);
    EXPECT_TRUE(r.joint.brake);  // the pose stays held until the first torque is there
    const CommB b = b_at(40);
    const double d = 0.3;
    const int before = r.joint.commands;  // 30 cycles and the zero STOP commanded
    ASSERT_EQ(r.cycle(b, d), 1u);
    ASSERT_EQ(r.joint.commands, before + 1);
    EXPECT_FALSE(r.joint.brake);
    const double resumed = r.joint.torque;

    Rig fresh(ControllerMode::vdc, p::Profile::compact16, 50);
    fresh.bring_up();
    fresh.joint.reading = r.joint.reading;
    ASSERT_EQ(fresh.cycle(b, d), 1u);
    ASSERT_EQ(fresh.joint.commands, 1);
    EXPECT_NEAR(resumed, fresh.joint.torque, 1e-12) << "fresh " << fresh.joint.torque;
    EXPECT_EQ(r.node->diagnostics().joint_velocity, fresh.node->diagnostics().joint_velocity);
    EXPECT_GT(std::abs(fresh.joint.torque), 0.1);  // a torque that can show a difference
    EXPECT_LT(std::abs(fresh.joint.torque), r.desc.limits.torque);
    // The same C was sent: Step 4 saw the same q̇_k and re-created the same accelerations.
    for (int i = 0; i < 6; ++i)
        EXPECT_NEAR(r.node->data().distal_required_net_force[i], fresh.node->data().distal_required_net_force[i],
                    1e-12);
}

// The parameter estimates are the module's learned physics, not filter state: a hold keeps them.
TEST(ModuleNode, ReEnableKeepsTheParameterEstimates) {
    ControlGains g;
    g.adaptation = true;
    g.link_update_gain = 1e-2;
    g.joint_update_gain = 1e-2;
    Rig r(ControllerMode::vdc, p::Profile::full32, 50, g);
    r.bring_up();
    for (int k = 0; k < 50; ++k) r.cycle(some_b(), 0.1);
    const Theta4 learned = r.node->data().joint_estimate;
    const Theta4 initial = make_module_model(r.desc, g).joint_initial;
    EXPECT_GT((learned - initial).norm(), 1e-6);
    ASSERT_EQ(r.send(r.master.command(p::StateCommandCode::stop)), 1u);
    ASSERT_EQ(r.send(r.master.command(p::StateCommandCode::enable)), 1u);
    ASSERT_EQ(r.node->state(), State::enabled);
    EXPECT_EQ(r.node->data().joint_estimate, learned);
}

// Spares: the serial rule and a node built without touching the joint.
TEST(ModuleNode, SpareSerialKeepsTheSuffixWithin16Characters) {
    EXPECT_EQ(spare_serial("m3", 1), "m3-r1");
    EXPECT_EQ(spare_serial("SN-0001", 12), "SN-0001-r12");
    EXPECT_EQ(spare_serial("0123456789abcdef", 1), "0123456789abc-r1");
    EXPECT_EQ(spare_serial("0123456789abcdef", 100), "0123456789a-r100");
    EXPECT_EQ(spare_serial("0123456789abc", 1), "0123456789abc-r1");  // exactly 16: nothing cut
    EXPECT_EQ(spare_serial("", 2), "-r2");
    EXPECT_LE(spare_serial("0123456789abcdef", 4294967295u).size(), kMaxSerial);
}

TEST(ModuleNode, NodeBuiltUntouchedLeavesTheJointAlone) {
    const RobotDescription robot = demo6();
    FakeJoint joint;
    joint.enabled = true;
    joint.brake = false;
    joint.torque = 1.5;
    NodeRecipe recipe;
    recipe.serial = "m1";
    const NodeParts spare = build_node(robot.modules[0], recipe, "m1-r1", joint, nullptr, JointAtStart::untouched);
    EXPECT_TRUE(joint.enabled);
    EXPECT_FALSE(joint.brake);
    EXPECT_EQ(joint.torque, 1.5);
    EXPECT_EQ(spare.node->state(), State::boot);
    EXPECT_EQ(std::string(spare.node->identity().serial.data(), p::fixed_text_length(spare.node->identity().serial)),
              "m1-r1");
    EXPECT_EQ(*spare.descriptor_text, module_to_yaml(robot.modules[0]));
    EXPECT_EQ(spare.node->identity().descriptor_text.data(),
              reinterpret_cast<const std::uint8_t*>(spare.descriptor_text->data()));
    spare.node->safe_stop();  // what the host does on its RT thread at the swap
    EXPECT_FALSE(joint.enabled);
    EXPECT_TRUE(joint.brake);
    EXPECT_EQ(joint.torque, 0.0);
    // Made safe at construction by default, as every node the host starts with.
    FakeJoint other;
    other.enabled = true;
    other.brake = false;
    const NodeParts first = build_node(robot.modules[0], recipe, "m1", other, nullptr);
    EXPECT_FALSE(other.enabled);
    EXPECT_TRUE(other.brake);
    EXPECT_THROW(build_node(robot.modules[0], recipe, "serial-too-long-17", other, nullptr), std::invalid_argument);
    EXPECT_THROW(build_node(robot.modules[0], recipe, "caf\xc3\xa9", other, nullptr), std::invalid_argument);
}

// The brake lets go with the first torque after ENABLE, not at ENABLE: in between the joint
// would carry its load with no torque and move (a step in the first torque after a hold).
// The torque is commanded before the brake is released, so the drive has it when it can act.
TEST(ModuleNode, BrakeReleasedWithTheFirstTorqueNotAtEnable) {
    struct OrderJoint final : drv::JointHardware {
        std::vector<std::string> calls;
        bool on = false;
        bool read(drv::JointReading& out) noexcept override {
            out = {0.1, 0.0, true, 1};
            return true;
        }
        bool command_torque(double t) noexcept override {
            calls.push_back(t == 0.0 ? "torque 0" : "torque");
            return on;
        }
        bool enable() noexcept override {
            calls.push_back("enable");
            on = true;
            return true;
        }
        void disable() noexcept override {
            calls.push_back("disable");
            on = false;
        }
        void set_brake(bool engaged) noexcept override { calls.push_back(engaged ? "brake on" : "brake off"); }
        drv::FaultBits faults() const noexcept override { return 0; }
        void clear_faults() noexcept override {}
    } joint;
    Rig r(ControllerMode::torque);  // the rig's own joint is not used: a second node on `joint`
    const std::string text = r.text;
    NodeIdentity id;
    id.descriptor_text = {reinterpret_cast<const std::uint8_t*>(text.data()), text.size()};
    NodeOptions torque;
    torque.controller = ControllerMode::torque;
    ModuleNode node(r.desc, ControlGains{}, id, torque, joint);
    const auto send = [&](const Frame& f, bool unicast = false) {
        return node.handle(f, r.now, unicast, r.out, true).replies;
    };
    ASSERT_EQ(send(r.master.configure(1), true), 1u);
    joint.calls.clear();
    ASSERT_EQ(send(r.master.command(p::StateCommandCode::enable)), 1u);
    EXPECT_EQ(joint.calls, (std::vector<std::string>{"enable"}));
    for (int k = 0; k < 2; ++k) {
        ++r.master.cycle;
        r.now += 1'000'000;
        ASSERT_EQ(send(r.master.a_request()), 1u);
        EXPECT_EQ(send(r.master.d(1.0)), 0u);
    }
    EXPECT_EQ(joint.calls, (std::vector<std::string>{"enable", "torque", "brake off", "torque"}));
    joint.calls.clear();
    ASSERT_EQ(send(r.master.command(p::StateCommandCode::stop)), 1u);
    EXPECT_EQ(joint.calls, (std::vector<std::string>{"torque 0", "disable", "brake on"}));
    // Enabled again: held again until the first torque.
    joint.calls.clear();
    ASSERT_EQ(send(r.master.command(p::StateCommandCode::enable)), 1u);
    ++r.master.cycle;
    r.now += 1'000'000;
    ASSERT_EQ(send(r.master.a_request()), 1u);
    EXPECT_EQ(send(r.master.d(1.0)), 0u);
    EXPECT_EQ(joint.calls, (std::vector<std::string>{"enable", "torque", "brake off"}));
}

// With a key: a frame is used only with its sender's valid tag (untagged, forged with another
// key, or tagged as another sender: refused and counted before anything of it is used), and
// every reply carries the node's own tag. A station that spoofs the master's MAC but has no
// key cannot command a torque.
// A node with the bus key, and the test's master holding it too (tests/common/session_tagger.hpp).
struct KeyedRig {
    Rig r{ControllerMode::torque};
    test::SessionTagger master;
    p::AuthKey forger;
    const std::array<std::uint8_t, 6> master_mac{0x02, 0, 0, 0, 0, 0xfe}, module_mac{0x02, 0, 0, 0, 1, 1};
    std::unique_ptr<ModuleNode> node;

    KeyedRig() {
        master.bus.id = 1;
        master.bus.bytes.fill(0x42);
        master.master_nonce.fill(0x17);
        master.master_id = master_mac;
        master.session = r.master.session;
        forger = master.bus;
        forger.bytes[0] ^= 0xFF;
        NodeOptions o;
        o.controller = ControllerMode::torque;
        o.watchdog_periods = 50;
        o.auth = master.bus;
        o.identity = module_mac;
        o.identity_size = 6;
        o.nonce_seed.fill(0x99);
        NodeIdentity id;
        id.name = p::fixed_text<32>(r.desc.name.c_str());
        id.descriptor_text = {reinterpret_cast<const std::uint8_t*>(r.text.data()), r.text.size()};
        node = std::make_unique<ModuleNode>(r.desc, ControlGains{}, id, o, r.joint);
    }
    // `f` tagged as vdc-master tags it, or with `key`; `nonce`: the bus key with the master's nonce.
    Frame tagged(Frame f, const std::optional<p::AuthKey>& key = std::nullopt) const {
        f.resize(f.size() + p::kNonceBytes + p::kAuthTagBytes);
        const p::Encoded e = master.tag(f, f.size() - p::kNonceBytes - p::kAuthTagBytes, key);
        EXPECT_TRUE(e.ok());
        f.resize(e.length);
        return f;
    }
    std::size_t send(const Frame& f, bool unicast = false) {
        return node->handle(f, r.now, unicast, r.out, true, master_mac).replies;
    }
    std::span<const std::uint8_t> reply(std::size_t i = 0) const { return r.reply(i); }
    // CONFIGURE (the master's sequence: r.master.cycle), learn the module's key; then ENABLE
    // under it with the next sequence.
    void bring_up() {
        ASSERT_EQ(send(tagged(r.master.configure(1)), true), 1u);
        ASSERT_TRUE(master.learn(reply(), module_mac)) << "the acceptance of CONFIGURE carries the module's nonce";
        ++r.master.cycle;
        ASSERT_EQ(send(tagged(r.master.command(p::StateCommandCode::enable)), true), 1u);
        ASSERT_EQ(node->state(), State::enabled);
    }
};

TEST(ModuleNode, WithAKeyOnlyTheMastersTaggedFramesAreUsed) {
    KeyedRig k;
    Rig& r = k.r;
    EXPECT_EQ(k.send(r.master.discovery()), 0u);
    EXPECT_EQ(k.node->counters().auth_no_tag, 1u);
    ASSERT_EQ(k.send(k.tagged(r.master.discovery())), 1u);
    const auto rv = p::decode_message(k.reply());
    ASSERT_TRUE(rv.ok());
    EXPECT_EQ(p::check_auth_tag(rv.value, k.reply(), k.master.bus, k.module_mac), p::AuthCheck::ok);
    EXPECT_EQ(p::check_auth_tag(rv.value, k.reply(), k.master.bus, k.master_mac), p::AuthCheck::bad_tag);
    // A CONFIGURE under the bus key but without the master's nonce starts no session.
    Frame no_nonce = r.master.configure(1);
    no_nonce.resize(no_nonce.size() + p::kAuthTagBytes);
    ASSERT_TRUE(p::add_auth_tag(no_nonce, no_nonce.size() - p::kAuthTagBytes, k.master.bus, k.master_mac).ok());
    EXPECT_EQ(k.send(no_nonce, true), 0u);
    EXPECT_EQ(k.node->counters().auth_wrong_key, 1u);
    ASSERT_EQ(k.send(k.tagged(r.master.configure(1)), true), 1u);
    ASSERT_TRUE(k.master.learn(k.reply(), k.module_mac));
    // Before the master has shown it knows the module's nonce, an A request is answered (it
    // only reads the joint) but no B or D counts.
    ++r.master.cycle;
    EXPECT_EQ(k.send(k.tagged(r.master.a_request())), 1u);
    EXPECT_EQ(k.send(k.tagged(r.master.d(1.0))), 0u);
    EXPECT_EQ(k.node->counters().auth_unconfirmed, 1u);
    ASSERT_EQ(k.send(k.tagged(r.master.command(p::StateCommandCode::enable)), true), 1u);
    ASSERT_EQ(k.node->state(), State::enabled);
    {  // the module's answer goes under its key
        const auto v = p::decode_message(k.reply());
        ASSERT_TRUE(v.ok());
        EXPECT_EQ(p::check_auth_tag(v.value, k.reply(), *k.master.module, k.module_mac), p::AuthCheck::ok);
        EXPECT_EQ(p::check_auth_tag(v.value, k.reply(), k.master.bus, k.module_mac), p::AuthCheck::bad_tag);
    }
    ++r.master.cycle;
    ASSERT_EQ(k.send(k.tagged(r.master.a_request())), 1u);
    EXPECT_EQ(k.send(k.tagged(r.master.d(9.0), k.forger)), 0u);      // the master's MAC, another key
    EXPECT_EQ(k.send(r.master.d(9.0)), 0u);                          // the master's MAC, no tag
    EXPECT_EQ(k.send(k.tagged(r.master.d(9.0), k.master.bus)), 0u);  // the bus key instead of the session's
    // Tagged by the master, but arriving as another station's (a relay): refused too.
    EXPECT_EQ(k.node->handle(k.tagged(r.master.d(9.0)), r.now, false, r.out, true, k.module_mac).replies, 0u);
    EXPECT_EQ(r.joint.commands, 0);
    EXPECT_EQ(k.send(k.tagged(r.master.d(1.25))), 0u);
    EXPECT_EQ(r.joint.commands, 1);
    EXPECT_FLOAT_EQ(r.joint.torque, 1.25f);
    EXPECT_EQ(k.node->counters().auth_no_tag, 2u);
    EXPECT_EQ(k.node->counters().auth_bad_tag, 3u);
}

// The authenticated path under mutation: the session's own frames (A, D, state commands),
// each with 1-3 random bytes changed anywhere before the CRC and the CRC made right again (so
// only the tag can refuse them), 20000 times. None is used: no torque, no state change, every
// one counted as refused.
TEST(ModuleNode, WithAKeyNoAlteredFrameOfTheSessionIsUsed) {
    KeyedRig k;
    Rig& r = k.r;
    k.bring_up();
    ++r.master.cycle;
    std::vector<Frame> originals{k.tagged(r.master.a_request()), k.tagged(r.master.d(3.0)),
                                 k.tagged(r.master.command(p::StateCommandCode::disable)),
                                 k.tagged(r.master.command(p::StateCommandCode::stop, p::kBroadcast)),
                                 k.tagged(r.master.configure(1)), k.tagged(r.master.discovery())};
    std::mt19937 rng(20261216);
    const int commands = r.joint.commands;
    const auto before = k.node->counters();
    const int n = 20000;
    for (int i = 0; i < n; ++i) {
        Frame f = originals[rng() % originals.size()];
        const int changes = 1 + static_cast<int>(rng() % 3);
        for (int c = 0; c < changes; ++c) f[rng() % (f.size() - 4)] ^= static_cast<std::uint8_t>(1 + rng() % 255);
        const std::uint32_t crc = p::crc32c(std::span<const std::uint8_t>(f).first(f.size() - 4));
        for (int b = 0; b < 4; ++b) f[f.size() - 4 + b] = static_cast<std::uint8_t>(crc >> (24 - 8 * b));
        ASSERT_EQ(k.send(f, i % 2 == 0), 0u) << "an altered frame was answered (iteration " << i << ")";
    }
    const auto& c = k.node->counters();
    EXPECT_EQ(k.node->state(), State::enabled);
    EXPECT_EQ(r.joint.commands, commands);
    const std::uint64_t refused = (c.decode_errors - before.decode_errors) + (c.crc_errors - before.crc_errors) +
                                  (c.not_addressed - before.not_addressed) +
                                  (c.auth_no_tag - before.auth_no_tag) + (c.auth_wrong_key - before.auth_wrong_key) +
                                  (c.auth_bad_tag - before.auth_bad_tag) + (c.auth_no_session - before.auth_no_session) +
                                  (c.auth_bus_keyed_command - before.auth_bus_keyed_command);
    EXPECT_EQ(refused, static_cast<std::uint64_t>(n));
    EXPECT_GT(c.auth_bad_tag - before.auth_bad_tag, static_cast<std::uint64_t>(n) / 2);
}

// A key on one side only is reported on the module's side too, at the 1st, 10th, 100th ...
// refusal of each kind (the daemon logs the records with what to do, docs/security.md).
TEST(ModuleNode, AKeyOnOneSideOnlyIsReportedRateLimited) {
    Rig r;  // no key
    KeyedRig k;
    for (int i = 0; i < 12; ++i) EXPECT_EQ(r.send(k.tagged(r.master.discovery())), 1u);  // tagged, used unchecked
    EXPECT_EQ(r.node->counters().tagged_without_key, 12u);
    std::vector<TransitionRecord> notes;
    TransitionRecord t;
    while (r.log.pop(t))
        if (t.kind == RecordKind::auth) notes.push_back(t);
    ASSERT_EQ(notes.size(), 2u);
    EXPECT_EQ(notes[0].auth, AuthNotice::tagged_without_key);
    EXPECT_EQ(notes[0].count, 1u);
    EXPECT_EQ(notes[1].count, 10u);
}

// Within a session every state command carries the master's management sequence: a captured
// DISABLE or ENABLE played again, or one older than the last, is refused and counted.
TEST(ModuleNode, WithAKeyAReplayedStateCommandIsRefused) {
    KeyedRig k;
    Rig& r = k.r;
    k.bring_up();
    const Frame enable = k.tagged(r.master.command(p::StateCommandCode::enable));  // sequence 101, used
    ++r.master.cycle;
    const Frame disable = k.tagged(r.master.command(p::StateCommandCode::disable));
    ASSERT_EQ(k.send(disable, true), 1u);
    ASSERT_EQ(k.node->state(), State::configured);
    EXPECT_EQ(k.send(enable, true), 0u);  // a replay of the ENABLE: the arm stays disabled
    EXPECT_EQ(k.send(disable, true), 0u);  // and of the DISABLE (a duplicate)
    EXPECT_EQ(k.node->state(), State::configured);
    EXPECT_EQ(k.node->counters().management_not_newer, 2u);
    ++r.master.cycle;
    ASSERT_EQ(k.send(k.tagged(r.master.command(p::StateCommandCode::enable)), true), 1u);  // the master's next
    EXPECT_EQ(k.node->state(), State::enabled);
}

// Frames of an earlier session, even the master's own CONFIGURE played again, never start that
// session again: the module answers a replayed CONFIGURE with a fresh nonce of its own, so the
// session's ENABLE (under the old module key) and its D (under the old group key, before any
// confirmation) are refused, and nothing moves. (Its A requests are answered: they read the joint.)
TEST(ModuleNode, WithAKeyAnEarlierSessionCannotBeReplayed) {
    KeyedRig k;
    Rig& r = k.r;
    const Frame configure = k.tagged(r.master.configure(1));
    k.bring_up();
    const Frame enable = k.tagged(r.master.command(p::StateCommandCode::enable));
    ++r.master.cycle;
    const Frame a = k.tagged(r.master.a_request());
    const Frame d = k.tagged(r.master.d(2.0));
    ASSERT_EQ(k.send(a), 1u);
    ASSERT_EQ(k.send(d), 0u);
    ASSERT_EQ(r.joint.commands, 1);
    ++r.master.cycle;
    ASSERT_EQ(k.send(k.tagged(r.master.command(p::StateCommandCode::stop)), true), 1u);  // the session ends
    ASSERT_NE(k.node->state(), State::enabled);
    const int commands = r.joint.commands;  // the stop's torque off included
    ASSERT_EQ(k.send(configure, true), 1u);  // the old CONFIGURE, replayed: taken, with a new nonce
    const auto v = p::decode_message(k.reply());
    ASSERT_TRUE(v.ok());
    EXPECT_NE(p::nonce_of(v.value), proto::Nonce{});
    EXPECT_EQ(k.send(enable, true), 0u);
    EXPECT_EQ(k.node->counters().auth_bad_tag, 1u);  // the old module key does not check
    EXPECT_EQ(k.send(a), 1u);
    for (int i = 0; i < 3; ++i) EXPECT_EQ(k.send(d), 0u);
    EXPECT_EQ(k.node->counters().auth_unconfirmed, 3u);
    EXPECT_NE(k.node->state(), State::enabled);
    EXPECT_EQ(r.joint.commands, commands);
    EXPECT_EQ(r.joint.torque, 0.0f);
}

// A lost B costs no torque: Step 8 runs with the last Step 4's products and this period's
// q̇_k, exactly as the core functions do it, for at most held_b_periods cycles in a row.
TEST(ModuleNode, ALostBIsBridgedByTheLastStep4ForAtMostItsHeldPeriods) {
    Rig r;
    r.bring_up();
    const double dt = 1e-3;
    ModuleModel model = make_module_model(r.desc, ControlGains{});
    ModuleData data = make_module_data(model, dt);
    const double d1 = 0.05;
    r.joint.reading = {0.3, 0.4, true, 7};
    r.cycle(some_b(), d1);
    ASSERT_EQ(r.joint.commands, 1);
    const CommB b_wire = p::decode_b_for(r.master.b(some_b()), r.master.cfg, 1).value.value;
    required_net_force(model, data, 0.3, 0.4, b_wire, dt);
    const CommD d1_wire = p::decode_d_for(r.master.d(d1), r.master.cfg, 1).value.value;
    ASSERT_DOUBLE_EQ(r.joint.torque, joint_control_torque(model, data, d1_wire, dt));

    const unsigned held = NodeOptions{}.held_b_periods;
    ASSERT_EQ(held, 3u);
    for (unsigned i = 0; i < held + 1; ++i) {
        ++r.master.cycle;
        r.now += 1'000'000;
        const double qd = 0.4 + 0.01 * (i + 1);
        r.joint.reading = {0.3, qd, true, 8 + i};
        const double dk = 0.05 + 0.01 * (i + 1);
        ASSERT_EQ(r.send(r.master.a_request()), 1u);
        // (this period's B is lost)
        EXPECT_EQ(r.send(r.master.d(dk)), 0u);
        if (i < held) {
            data.joint_velocity = qd;
            const CommD dw = p::decode_d_for(r.master.d(dk), r.master.cfg, 1).value.value;
            EXPECT_DOUBLE_EQ(r.joint.torque, joint_control_torque(model, data, dw, dt)) << "held " << i + 1;
            EXPECT_EQ(r.joint.commands, static_cast<int>(2 + i));
        } else {
            EXPECT_EQ(r.joint.commands, static_cast<int>(1 + held)) << "beyond the held periods: no torque";
        }
    }
    EXPECT_EQ(r.node->counters().d_with_held_b, held);
    EXPECT_EQ(r.node->counters().d_without_b, 1u);
    // A B again resets the run: the next loss is bridged again.
    r.cycle(some_b(), d1);
    EXPECT_EQ(r.joint.commands, static_cast<int>(2 + held));
    ++r.master.cycle;
    r.now += 1'000'000;
    ASSERT_EQ(r.send(r.master.a_request()), 1u);
    EXPECT_EQ(r.send(r.master.d(d1)), 0u);
    EXPECT_EQ(r.joint.commands, static_cast<int>(3 + held));
    EXPECT_EQ(r.node->counters().d_with_held_b, held + 1);
    EXPECT_EQ(r.node->state(), State::enabled);
}

// No B since ENABLE: nothing to hold, so no torque.
TEST(ModuleNode, NoHeldBBeforeTheFirstStep4OfAnEnable) {
    Rig r;
    r.bring_up();
    ++r.master.cycle;
    ASSERT_EQ(r.send(r.master.a_request()), 1u);
    EXPECT_EQ(r.send(r.master.d(0.1)), 0u);
    EXPECT_EQ(r.joint.commands, 0);
    EXPECT_EQ(r.node->counters().d_without_b, 1u);
    EXPECT_EQ(r.node->counters().d_with_held_b, 0u);
}

// A lost A request: the period's B opens it (the joint is read then), so B and D still act.
// Older cycles and cycles beyond the watchdog's window stay refused.
TEST(ModuleNode, ALostARequestIsOpenedByItsBAndTheTorqueStillActs) {
    Rig r;  // watchdog 3 periods: the window
    r.bring_up();
    r.cycle(some_b(), 0.1);
    ASSERT_EQ(r.joint.commands, 1);
    ++r.master.cycle;
    r.now += 1'000'000;
    r.joint.reading = {0.31, 0.2, true, 9};
    // (the A request is lost)
    ASSERT_EQ(r.send(r.master.b(some_b())), 1u);
    const auto c = p::decode_c_reply(r.reply(0), r.master.cfg);
    ASSERT_TRUE(c.ok());
    EXPECT_EQ(c.value.header.cycle, r.master.cycle);
    EXPECT_EQ(r.send(r.master.d(0.1)), 0u);
    EXPECT_EQ(r.joint.commands, 2);
    EXPECT_EQ(r.node->counters().a_request_missed, 1u);
    EXPECT_DOUBLE_EQ(r.node->diagnostics().joint_position, 0.31);  // read when B opened the period
    // The A request arriving late (reordered) is refused: its cycle is open already.
    EXPECT_EQ(r.send(r.master.a_request()), 0u);
    EXPECT_EQ(r.node->counters().cycle_not_newer, 1u);
    // A D alone (A and B lost) in torque-less vdc mode uses the held B.
    ++r.master.cycle;
    EXPECT_EQ(r.send(r.master.d(0.1)), 0u);
    EXPECT_EQ(r.joint.commands, 3);
    EXPECT_EQ(r.node->counters().a_request_missed, 2u);
    EXPECT_EQ(r.node->counters().d_with_held_b, 1u);
    // Beyond the window (more than the watchdog's 3 periods ahead): refused.
    const std::uint64_t stale = r.node->counters().stale_cycle;
    r.master.cycle += 4;
    EXPECT_EQ(r.send(r.master.b(some_b())), 0u);
    EXPECT_EQ(r.node->counters().stale_cycle, stale + 1);
    EXPECT_EQ(r.node->counters().a_request_missed, 2u);
}

// A D that waited in the queue for more than a period behind newer frames is not applied: a
// stalled daemon that wakes to five cycles' backlog applies only the one still within its period.
TEST(ModuleNode, ADThatWaitedLongerThanAPeriodIsNotApplied) {
    Rig r(ControllerMode::torque, p::Profile::full32, 50);
    r.bring_up();
    const std::int64_t period = 1'000'000;
    const std::int64_t wake = r.now + 6 * period;
    for (int k = 1; k <= 5; ++k) {  // arrived at 1, 2, ... 5 ms; all handled at 6 ms
        ++r.master.cycle;
        const std::int64_t arrived = r.now + k * period;
        ASSERT_EQ(r.node->handle(r.master.a_request(), wake, false, r.out, true, {}, arrived).replies, 1u);
        EXPECT_EQ(r.node->handle(r.master.d_joint_torque(0.1 * k), wake, false, r.out, true, {}, arrived + 300'000)
                      .replies,
                  0u);
    }
    EXPECT_EQ(r.joint.commands, 1) << "only the D that arrived within the last period";
    EXPECT_DOUBLE_EQ(r.joint.torque, 0.5);
    EXPECT_EQ(r.node->counters().d_too_old, 4u);
    // Exactly one period old is still its cycle's.
    ++r.master.cycle;
    const std::int64_t t = wake + period;
    ASSERT_EQ(r.node->handle(r.master.a_request(), t, false, r.out, true, {}, t - period).replies, 1u);
    EXPECT_EQ(r.node->handle(r.master.d_joint_torque(0.7), t, false, r.out, true, {}, t - period).replies, 0u);
    EXPECT_EQ(r.joint.commands, 2);
    EXPECT_EQ(r.node->counters().d_too_old, 4u);
}

// A D that waited longer than a period with nothing queued behind it is the newest torque the
// master sent: kept until the edge says the queue is empty, then applied (a single late frame
// must not leave the drive on an older torque). Dropped instead when a newer cycle comes first,
// or when the torque goes off meanwhile.
TEST(ModuleNode, ALateDAloneIsAppliedOnceTheQueueIsEmpty) {
    Rig r(ControllerMode::torque, p::Profile::full32, 50);
    r.bring_up();
    const std::int64_t period = 1'000'000;
    ++r.master.cycle;
    r.now += period;
    ASSERT_EQ(r.send(r.master.a_request()), 1u);
    // Arrived 1.5 periods before it is handled: kept, not yet applied.
    EXPECT_EQ(r.node->handle(r.master.d_joint_torque(0.25), r.now, false, r.out, true, {}, r.now - 3 * period / 2)
                  .replies,
              0u);
    EXPECT_EQ(r.joint.commands, 0);
    EXPECT_EQ(r.node->queue_drained(r.now, r.out), 0u);
    EXPECT_EQ(r.joint.commands, 1);
    EXPECT_DOUBLE_EQ(r.joint.torque, 0.25);
    EXPECT_EQ(r.node->counters().d_late_applied, 1u);
    EXPECT_EQ(r.node->counters().d_too_old, 0u);
    // Once only: a second drain (and a repeat of the frame) applies nothing more.
    EXPECT_EQ(r.node->queue_drained(r.now, r.out), 0u);
    EXPECT_EQ(r.node->handle(r.master.d_joint_torque(0.25), r.now, false, r.out, true, {}, r.now).replies, 0u);
    EXPECT_EQ(r.joint.commands, 1);

    // Late, but the next cycle's A request was queued behind it: overtaken, never applied.
    ++r.master.cycle;
    r.now += period;
    ASSERT_EQ(r.send(r.master.a_request()), 1u);
    r.node->handle(r.master.d_joint_torque(0.5), r.now, false, r.out, true, {}, r.now - 2 * period);
    ++r.master.cycle;
    ASSERT_EQ(r.send(r.master.a_request()), 1u);
    EXPECT_EQ(r.node->queue_drained(r.now, r.out), 0u);
    EXPECT_EQ(r.joint.commands, 1);
    EXPECT_EQ(r.node->counters().d_too_old, 1u);

    // Late, and the same cycle's D came again in time behind it: that one acts, the late one not.
    r.node->handle(r.master.d_joint_torque(0.6), r.now, false, r.out, true, {}, r.now - 2 * period);
    r.node->handle(r.master.d_joint_torque(0.6), r.now, false, r.out, true, {}, r.now);
    EXPECT_EQ(r.joint.commands, 2);
    EXPECT_EQ(r.node->queue_drained(r.now, r.out), 0u);
    EXPECT_EQ(r.joint.commands, 2);

    // Late, then a DISABLE queued behind it: the torque is off and stays off.
    ++r.master.cycle;
    r.now += period;
    ASSERT_EQ(r.send(r.master.a_request()), 1u);
    r.node->handle(r.master.d_joint_torque(0.7), r.now, false, r.out, true, {}, r.now - 2 * period);
    r.send(r.master.command(p::StateCommandCode::disable));
    ASSERT_NE(r.node->state(), State::enabled);
    const int commands = r.joint.commands;
    EXPECT_EQ(r.node->queue_drained(r.now, r.out), 0u);
    EXPECT_EQ(r.joint.commands, commands);
    EXPECT_EQ(r.node->counters().d_late_applied, 1u);
}

// The drive's own watchdog is armed at each configuration, one period behind the node's.
TEST(ModuleNode, TheDrivesWatchdogIsArmedOnePeriodBehindTheNodes) {
    Rig r(ControllerMode::vdc, p::Profile::full32, 7);
    r.bring_up();
    EXPECT_EQ(r.joint.watchdog_ns, 8 * 1'000'000);
    // Its trip is a fault of the node, reported as the cycle watchdog.
    r.joint.fault_bits = drv::fault::command_watchdog;
    ASSERT_EQ(r.node->tick(r.now, r.out), 1u);
    EXPECT_EQ(r.node->state(), State::fault);
    EXPECT_NE(status_of(r.reply(0)).fault_bits & p::fault::cycle_watchdog, 0u);
}

// DIAGNOSTICS_REQUEST is read-only and from anyone: asked by another station in the middle of
// a session, the node answers with its state, session, owner and counters, echoes the token,
// and nothing of the session changes (the next cycle's torque still acts, no state change).
TEST(ModuleNode, DiagnosticsAnswerAnyStationAndChangeNothing) {
    Rig r(ControllerMode::torque, p::Profile::full32, 50);
    const std::array<std::uint8_t, 6> master_mac{2, 0, 0, 0, 0, 1}, tool_mac{2, 0, 0, 0, 0, 9};
    ASSERT_EQ(r.send(r.master.discovery()), 1u);
    ASSERT_EQ(r.node->handle(r.master.configure(1), r.now, true, r.out, true, master_mac).replies, 1u);
    ASSERT_EQ(r.send(r.master.command(p::StateCommandCode::enable)), 1u);
    ++r.master.cycle;
    ASSERT_EQ(r.send(r.master.a_request()), 1u);
    ASSERT_EQ(r.send(r.master.d_joint_torque(1.5)), 0u);
    const auto before = r.node->counters();

    std::array<std::uint8_t, 1600> buf{};
    const Frame ask = take(buf, p::encode_diagnostics_request(buf, {0xABCD1234, 0, 0, {}}, p::Profile::compact16,
                                                              p::kBroadcast));
    ASSERT_EQ(r.node->handle(ask, r.now, false, r.out, false, tool_mac).replies, 1u);
    EXPECT_TRUE(r.out[0].to_sender);
    const auto d = p::decode_diagnostics_reply(r.reply(0));
    ASSERT_TRUE(d.ok()) << p::to_string(d.error);
    EXPECT_EQ(d.value.header.cycle, 0xABCD1234u);
    EXPECT_EQ(d.value.header.address, 1);
    EXPECT_EQ(d.value.body.state, p::ModuleState::enabled);
    EXPECT_EQ(d.value.body.flags, p::kDiagOwned);
    EXPECT_EQ(d.value.body.session, r.master.session);
    EXPECT_EQ(d.value.body.owner, master_mac);
    EXPECT_EQ(d.value.body.watchdog_periods, 50);
    EXPECT_EQ(d.value.body.fault_bits, 0u);
    EXPECT_EQ(d.value.body.counters[p::diag::frames], before.frames + 1);  // the request itself counts
    EXPECT_EQ(d.value.body.counters[p::diag::a_replies], before.a_replies);
    EXPECT_EQ(d.value.body.counters[p::diag::torques_applied], 1u);
    EXPECT_EQ(r.node->state(), State::enabled);
    EXPECT_EQ(r.node->counters().foreign_source, 0u);
    // The session goes on as before.
    ++r.master.cycle;
    ASSERT_EQ(r.send(r.master.a_request()), 1u);
    ASSERT_EQ(r.send(r.master.d_joint_torque(-2.0)), 0u);
    EXPECT_EQ(r.joint.commands, 2);
    EXPECT_FLOAT_EQ(r.joint.torque, -2.0f);

    // Addressed to another module: not answered.
    const Frame other = take(buf, p::encode_diagnostics_request(buf, {1, 0, 0, {}}, p::Profile::compact16, 7));
    EXPECT_EQ(r.node->handle(other, r.now, false, r.out, false, tool_mac).replies, 0u);
    // After the watchdog ends the session: not owned any more, the fault named, the owner kept.
    ASSERT_EQ(r.node->tick(r.now + 100'000'000, r.out), 1u);
    ASSERT_EQ(r.node->handle(ask, r.now + 100'000'000, true, r.out, false, tool_mac).replies, 1u);
    const auto f = p::decode_diagnostics_reply(r.reply(0));
    ASSERT_TRUE(f.ok());
    EXPECT_EQ(f.value.body.state, p::ModuleState::fault);
    EXPECT_EQ(f.value.body.flags, 0);
    EXPECT_EQ(f.value.body.owner, master_mac);  // the station commands must still come from
    EXPECT_EQ(f.value.body.fault_bits, p::fault::cycle_watchdog);
    EXPECT_EQ(f.value.body.counters[p::diag::watchdog_trips], 1u);
}
