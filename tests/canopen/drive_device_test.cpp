// The simulated CiA 402 drive (vdc-drive-sim's DriveDevice) in process, frames in and out:
// boot-up, identity by SDO, NMT, SYNC-driven PDOs with the torque reaching the joint scaled,
// the power state machine by RPDO, faults with their EMCY (over-torque, commanded, SYNC loss),
// fault reset, heartbeats, and the virtual arm's shared segment as the joint.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <vector>

#include "drive_device.hpp"
#include "joint_model.hpp"
#include "segment_joint.hpp"
#include "vdcbus/canopen/cia402.hpp"
#include "vdcbus/canopen/cia402_pdo.hpp"
#include "vdcbus/canopen/cob_id.hpp"
#include "vdcbus/canopen/emcy.hpp"
#include "vdcbus/canopen/nmt.hpp"
#include "vdcbus/canopen/sdo_client.hpp"
#include "vdcbus/drivers/shared_segment.hpp"
#include "vdcbus/rt/clock.hpp"

using namespace vdc;
using namespace vdc::canopen;
using namespace vdc::drive_sim;
namespace c4 = vdc::canopen::cia402;

namespace {
constexpr std::uint8_t kNode = 3;
constexpr std::int64_t kMs = 1'000'000;

// Records what the drive asks of its joint; the position is set by the test.
struct RecordingJoint final : JointModel {
    double q = 0.0, qd = 0.0;
    bool power = false, brake = true;
    double torque = 0.0;
    double advanced = 0.0;
    bool valid = true;
    int actuations = 0;
    void advance(double dt) noexcept override { advanced += dt; }
    bool sample(double& p, double& v) noexcept override {
        p = q;
        v = qd;
        return valid;
    }
    void actuate(bool pw, bool br, double t) noexcept override {
        power = pw;
        brake = br;
        torque = pw && !br ? t : 0.0;
        ++actuations;
    }
    double applied_torque() const noexcept override { return torque; }
};

struct Bench {
    DriveConfig cfg;
    RecordingJoint joint;
    std::unique_ptr<DriveDevice> drive;
    Outbox out;
    std::int64_t now = 1000 * kMs;
    std::vector<Frame> sent;

    explicit Bench(DriveConfig c = {}) : cfg(c) {
        cfg.node = kNode;
        drive = std::make_unique<DriveDevice>(cfg, joint);
        drive->power_on(now, out);
        take();
    }
    std::vector<Frame> take() {
        std::vector<Frame> f(out.frames.begin(), out.frames.begin() + static_cast<long>(out.size));
        out.clear();
        sent.insert(sent.end(), f.begin(), f.end());
        return f;
    }
    std::vector<Frame> in(const Frame& f) {
        drive->on_frame(f, now, out);
        return take();
    }
    std::vector<Frame> sync(std::int64_t dt = 10 * kMs) {
        now += dt;
        return in(make_frame(cob::sync, {}));
    }
    // One SDO transfer to its end; the abort code or 0.
    AbortCode sdo_down(std::uint16_t i, std::uint8_t s, std::uint32_t v, std::size_t n) {
        SdoClient c(kNode);
        std::uint8_t b[4];
        put_u32(b, v);
        return run(c, c.start_download(i, s, {b, n}, now));
    }
    std::uint32_t sdo_up(std::uint16_t i, std::uint8_t s, AbortCode* abort = nullptr) {
        SdoClient c(kNode);
        const AbortCode a = run(c, c.start_upload(i, s, now));
        if (abort) *abort = a;
        return c.value();
    }
    AbortCode run(SdoClient& c, Frame req) {
        for (int i = 0; i < 100; ++i) {
            const auto r = in(req);
            if (r.empty()) break;
            const auto next = c.on_response(r.back(), now);
            if (!next) break;
            req = *next;
        }
        return c.state() == SdoState::done ? 0 : c.abort_code();
    }
    void start() { in(nmt_frame(NmtCommand::start, kNode)); }
    // Steps the power state machine by RPDO + SYNC until operation enabled.
    void enable() {
        ASSERT_EQ(sdo_down(c4::obj::modes_of_operation, 0, 10, 1), 0u);
        start();
        for (std::uint16_t cw : {0x0006, 0x0007, 0x000F}) {
            in(c4::encode(kNode, c4::Rpdo1{cw, 0}));
            sync();
        }
        ASSERT_EQ(drive->power_state(), c4::State::operation_enabled);
    }
    static const Frame* find(const std::vector<Frame>& fs, std::uint32_t id) {
        for (const auto& f : fs)
            if (f.id == id) return &f;
        return nullptr;
    }
};
}  // namespace

TEST(DriveDevice, BootsIntoPreOperationalWithABootUpMessage) {
    Bench b;
    ASSERT_EQ(b.sent.size(), 1u);
    EXPECT_EQ(b.sent[0], make_frame(0x703, {0x00}));
    EXPECT_EQ(b.drive->nmt_state(), NmtState::pre_operational);
    EXPECT_EQ(b.drive->power_state(), c4::State::switch_on_disabled);
    // No PDOs before NMT start: a SYNC is ignored.
    EXPECT_TRUE(b.sync().empty());
}

TEST(DriveDevice, IdentityObjectsBySdo) {
    Bench b;
    EXPECT_EQ(b.sdo_up(0x1000, 0), 0x00020192u);
    EXPECT_EQ(b.sdo_up(0x1018, 0), 4u);
    EXPECT_EQ(b.sdo_up(0x1018, 2), 0x402u);
    EXPECT_EQ(b.sdo_up(0x1018, 4), 1u);
    EXPECT_EQ(b.sdo_up(0x1014, 0), 0x83u);
    EXPECT_EQ(b.sdo_up(0x1017, 0), 100u);
    EXPECT_EQ(b.sdo_up(c4::obj::motor_rated_torque, 0), 1270u);  // 1.27 N·m
    EXPECT_EQ(b.sdo_up(c4::obj::encoder_resolution, 1), 131072u);
    EXPECT_EQ(b.sdo_up(c4::obj::supported_modes, 0), 1u << 9);
    AbortCode a = 0;
    b.sdo_up(0x1018, 5, &a);
    EXPECT_EQ(a, abort_code::no_sub_index);
    b.sdo_up(0x6098, 0, &a);
    EXPECT_EQ(a, abort_code::no_object);
    EXPECT_EQ(b.sdo_down(0x1000, 0, 1, 4), abort_code::write_read_only);
    EXPECT_EQ(b.sdo_down(c4::obj::modes_of_operation, 0, 8, 1), abort_code::invalid_value);  // only 10
    EXPECT_EQ(b.sdo_down(c4::obj::modes_of_operation, 0, 10, 1), 0u);
    EXPECT_EQ(b.sdo_up(c4::obj::modes_display, 0), 10u);
}

TEST(DriveDevice, SyncSendsTpdosAndAppliesTheRpdoScaled) {
    Bench b;
    b.enable();
    EXPECT_TRUE(b.joint.power);
    EXPECT_FALSE(b.joint.brake);
    // +2.54 N·m at the joint = 20 per mille of 1.27 N·m through a 100:1 gear.
    b.in(c4::encode(kNode, c4::Rpdo1{0x000F, 20}));
    EXPECT_DOUBLE_EQ(b.joint.torque, 0.0);  // acts at the SYNC, not before
    b.joint.q = 1.0;
    b.joint.qd = -0.5;
    const auto f = b.sync();
    EXPECT_DOUBLE_EQ(b.joint.torque, 2.54);
    const Frame* t1 = Bench::find(f, 0x183);
    const Frame* t2 = Bench::find(f, 0x283);
    ASSERT_TRUE(t1 && t2);
    const auto p1 = c4::decode_tpdo1(*t1);
    EXPECT_EQ(c4::decode_state(p1->statusword), c4::State::operation_enabled);
    EXPECT_EQ(p1->statusword, 0x1237);  // remote, drive follows the command
    EXPECT_EQ(p1->position, std::lround(1.0 * 131072 * 100 / (2 * M_PI)));
    const auto p2 = c4::decode_tpdo2(*t2);
    EXPECT_EQ(p2->velocity, std::lround(-0.5 * 131072 * 100 / (2 * M_PI)));
    EXPECT_EQ(p2->torque, 20);
    EXPECT_EQ(b.drive->counters().torque_actual, 20);
    EXPECT_NEAR(b.joint.advanced, 0.03, 1e-12);  // four SYNCs: three 10 ms intervals after the first
}

// RPDO1 event-driven (transmission type 255, what Cia402Joint maps): its torque acts when it
// arrives, after the joint advanced to that moment; a SYNC then samples and sends the TPDOs
// without acting again (an arm stepped per torque must not be stepped by the SYNC too).
TEST(DriveDevice, EventDrivenRpdoActsOnArrivalAndTheSyncOnlySamples) {
    Bench b;
    ASSERT_EQ(b.sdo_down(0x1400, 1, 0x80000203, 4), 0u);  // invalid while its type changes
    ASSERT_EQ(b.sdo_down(0x1400, 2, 255, 1), 0u);
    ASSERT_EQ(b.sdo_down(0x1400, 1, 0x00000203, 4), 0u);
    ASSERT_EQ(b.sdo_down(c4::obj::modes_of_operation, 0, 10, 1), 0u);
    b.start();
    for (std::uint16_t cw : {0x0006, 0x0007, 0x000F}) b.in(c4::encode(kNode, c4::Rpdo1{cw, 0}));
    EXPECT_EQ(b.drive->power_state(), c4::State::operation_enabled) << "each RPDO acted without a SYNC";
    b.sync();
    const int before = b.joint.actuations;
    const double advanced = b.joint.advanced;
    b.now += 4 * kMs;
    b.in(c4::encode(kNode, c4::Rpdo1{0x000F, 20}));
    EXPECT_DOUBLE_EQ(b.joint.torque, 2.54);                 // at once
    EXPECT_NEAR(b.joint.advanced - advanced, 0.004, 1e-12);  // the 4 ms before it, with the old torque
    EXPECT_EQ(b.joint.actuations, before + 1);
    b.joint.q = 1.0;
    const auto f = b.sync(6 * kMs);
    EXPECT_EQ(b.joint.actuations, before + 1) << "the SYNC acted again";
    EXPECT_NEAR(b.joint.advanced - advanced, 0.010, 1e-12);
    EXPECT_EQ(c4::decode_tpdo1(*Bench::find(f, 0x183))->position, std::lround(1.0 * 131072 * 100 / (2 * M_PI)));
    EXPECT_EQ(c4::decode_tpdo2(*Bench::find(f, 0x283))->torque, 20);
    // A fault reaction finishing at a SYNC still takes the power off then.
    ASSERT_EQ(b.sdo_down(0x2000, 0, 0x4310, 2), 0u);
    EXPECT_FALSE(b.joint.power);
    b.sync();
    EXPECT_EQ(b.drive->power_state(), c4::State::fault);
    EXPECT_FALSE(b.joint.power);
}

TEST(DriveDevice, DirectionAndOffsetOfTheMounting) {
    DriveConfig c;
    c.scaling.direction = -1;
    c.scaling.position_offset = 0.5;
    Bench b(c);
    b.enable();
    b.in(c4::encode(kNode, c4::Rpdo1{0x000F, 20}));
    b.joint.q = 0.5 + 0.25;
    const auto f = b.sync();
    EXPECT_DOUBLE_EQ(b.joint.torque, -2.54);
    EXPECT_EQ(c4::decode_tpdo1(*Bench::find(f, 0x183))->position, -std::lround(0.25 * 131072 * 100 / (2 * M_PI)));
}

TEST(DriveDevice, HaltAndDisabledGiveNoTorque) {
    Bench b;
    b.enable();
    b.in(c4::encode(kNode, c4::Rpdo1{0x010F, 100}));  // halt
    auto f = b.sync();
    EXPECT_DOUBLE_EQ(b.joint.torque, 0.0);
    EXPECT_TRUE(b.joint.brake);
    EXPECT_EQ(c4::decode_tpdo2(*Bench::find(f, 0x283))->torque, 0);
    EXPECT_EQ(c4::decode_tpdo1(*Bench::find(f, 0x183))->statusword & 0x1400, 0x0400);  // halted: not following
    b.in(c4::encode(kNode, c4::Rpdo1{0x0000, 100}));  // disable voltage
    b.sync();
    EXPECT_EQ(b.drive->power_state(), c4::State::switch_on_disabled);
    EXPECT_FALSE(b.joint.power);
    EXPECT_DOUBLE_EQ(b.joint.torque, 0.0);
}

TEST(DriveDevice, NoTorqueWithoutModeTen) {
    Bench b;
    b.start();
    for (std::uint16_t cw : {0x0006, 0x0007, 0x000F}) {
        b.in(c4::encode(kNode, c4::Rpdo1{cw, 50}));
        b.sync();
    }
    EXPECT_EQ(b.drive->power_state(), c4::State::operation_enabled);
    EXPECT_DOUBLE_EQ(b.joint.torque, 0.0);
}

TEST(DriveDevice, SustainedOverTorqueFaultsWithEmcy8311) {
    DriveConfig c;
    c.max_torque = 1000;
    c.over_torque_cycles = 3;
    Bench b(c);
    b.enable();
    b.in(c4::encode(kNode, c4::Rpdo1{0x000F, 1500}));
    auto f = b.sync();
    EXPECT_DOUBLE_EQ(b.joint.torque, 127.0);  // clipped to 1000 per mille
    EXPECT_NE(c4::decode_tpdo1(*Bench::find(f, 0x183))->statusword & c4::sw::internal_limit, 0);
    b.sync();
    f = b.sync();
    const Frame* e = Bench::find(f, 0x083);
    ASSERT_TRUE(e);
    const auto emcy = decode_emcy(*e);
    EXPECT_EQ(emcy->error_code, 0x8311);
    EXPECT_EQ(emcy->error_register, 0x21);
    EXPECT_EQ(b.drive->power_state(), c4::State::fault_reaction_active);
    EXPECT_FALSE(b.joint.power);
    b.sync();
    EXPECT_EQ(b.drive->power_state(), c4::State::fault);
    EXPECT_EQ(b.sdo_up(c4::obj::error_code, 0), 0x8311u);
    EXPECT_EQ(b.sdo_up(0x1001, 0), 0x21u);
    EXPECT_EQ(b.sdo_up(0x1003, 0), 1u);
    EXPECT_EQ(b.sdo_up(0x1003, 1), 0x8311u);
}

TEST(DriveDevice, FaultResetSendsErrorResetEmcy) {
    Bench b;
    b.enable();
    // A commanded fault through the manufacturer object 0x2000.
    ASSERT_EQ(b.sdo_down(0x2000, 0, 0x4310, 2), 0u);
    const Frame* e = Bench::find(b.sent, 0x083);
    ASSERT_TRUE(e);
    EXPECT_EQ(*e, make_frame(0x083, {0x10, 0x43, 0x09, static_cast<std::uint8_t>(c4::State::fault_reaction_active), 0x05,
                                     0, 0, 0}));
    b.sync();
    EXPECT_EQ(b.drive->power_state(), c4::State::fault);
    b.sent.clear();
    b.in(c4::encode(kNode, c4::Rpdo1{0x0000, 0}));
    b.sync();
    b.in(c4::encode(kNode, c4::Rpdo1{0x0080, 0}));
    const auto f = b.sync();
    EXPECT_EQ(b.drive->power_state(), c4::State::switch_on_disabled);
    const Frame* r = Bench::find(f, 0x083);
    ASSERT_TRUE(r);
    EXPECT_EQ(decode_emcy(*r)->error_code, 0x0000);
    EXPECT_EQ(decode_emcy(*r)->error_register, 0x00);
    EXPECT_EQ(b.drive->counters().fault_resets, 1u);
    EXPECT_EQ(b.sdo_up(0x1001, 0), 0u);
}

TEST(DriveDevice, ControlwordBySdoActsAtOnce) {
    Bench b;
    ASSERT_EQ(b.sdo_down(c4::obj::controlword, 0, 0x0006, 2), 0u);
    EXPECT_EQ(b.drive->power_state(), c4::State::ready_to_switch_on);
    EXPECT_EQ(b.sdo_up(c4::obj::statusword, 0), 0x0231u);
}

TEST(DriveDevice, QuickStopByRpdo) {
    Bench b;
    b.enable();
    b.in(c4::encode(kNode, c4::Rpdo1{0x0002, 100}));
    auto f = b.sync();
    EXPECT_EQ(c4::decode_state(c4::decode_tpdo1(*Bench::find(f, 0x183))->statusword), c4::State::quick_stop_active);
    EXPECT_DOUBLE_EQ(b.joint.torque, 0.0);
    f = b.sync();
    EXPECT_EQ(c4::decode_state(c4::decode_tpdo1(*Bench::find(f, 0x183))->statusword), c4::State::switch_on_disabled);
}

TEST(DriveDevice, HeartbeatProducerFollows1017) {
    Bench b;
    b.drive->poll(b.now + 99 * kMs, b.out);
    EXPECT_TRUE(b.take().empty());
    b.drive->poll(b.now + 100 * kMs, b.out);
    EXPECT_EQ(b.take(), (std::vector<Frame>{make_frame(0x703, {0x7F})}));
    ASSERT_EQ(b.sdo_down(0x1017, 0, 0, 2), 0u);  // off
    b.drive->poll(b.now + 10'000 * kMs, b.out);
    EXPECT_TRUE(b.take().empty());
}

TEST(DriveDevice, SyncLossFaultsWhenTheWatchdogIsOn) {
    DriveConfig c;
    c.sync_timeout_ns = 50 * kMs;
    Bench b(c);
    b.enable();
    b.drive->poll(b.now + 50 * kMs, b.out);
    EXPECT_TRUE(b.take().empty());
    b.drive->poll(b.now + 51 * kMs, b.out);
    const auto f = b.take();
    ASSERT_EQ(f.size(), 1u);
    EXPECT_EQ(decode_emcy(f[0])->error_code, 0x8100);
    EXPECT_EQ(b.drive->counters().sync_timeouts, 1u);
}

TEST(DriveDevice, ResetCommunicationRestoresPdosAndBootsAgain) {
    Bench b;
    b.enable();
    ASSERT_EQ(b.sdo_down(0x1800, 1, 0x80000183, 4), 0u);  // TPDO1 off ...
    b.sent.clear();
    const auto f = b.in(nmt_frame(NmtCommand::reset_communication, kNode));
    EXPECT_EQ(f, (std::vector<Frame>{make_frame(0x703, {0x00})}));
    EXPECT_EQ(b.drive->nmt_state(), NmtState::pre_operational);
    EXPECT_EQ(b.drive->power_state(), c4::State::switch_on_disabled);
    EXPECT_EQ(b.sdo_up(0x1800, 1), 0x183u);  // ... back to its default
    EXPECT_EQ(b.sdo_up(c4::obj::modes_display, 0), 10u);  // application objects stay
    b.in(nmt_frame(NmtCommand::reset_node, 0));
    EXPECT_EQ(b.sdo_up(c4::obj::modes_display, 0), 0u);
}

TEST(DriveDevice, InvalidSensorSampleIsAnEncoderFault) {
    Bench b;
    b.enable();
    b.joint.valid = false;
    const auto f = b.sync();
    EXPECT_EQ(b.drive->counters().sensor_errors, 1u);
    const Frame* e = Bench::find(f, 0x083);
    ASSERT_TRUE(e);
    EXPECT_EQ(decode_emcy(*e)->error_code, 0x7305);
    EXPECT_EQ(b.drive->power_state(), c4::State::fault_reaction_active);
    EXPECT_FALSE(b.joint.power);
    b.sync();  // once: no second EMCY while in fault
    EXPECT_EQ(b.drive->counters().emcys, 1u);
    EXPECT_EQ(b.drive->counters().sensor_errors, 2u);
}

TEST(OwnJoint, IntegratesInertiaAndFriction) {
    OwnJointParams p;
    p.inertia = 0.5;
    p.viscous = 0.0;
    p.coulomb = 0.0;
    OwnJoint j(p);
    j.actuate(true, false, 1.0);
    j.advance(1.0);
    double q = 0, qd = 0;
    j.sample(q, qd);
    EXPECT_NEAR(qd, 2.0, 1e-9);     // τ/J · t
    EXPECT_NEAR(q, 1.0, 2e-3);      // ½ a t², Euler in 1 ms steps
    j.actuate(true, true, 1.0);     // brake
    j.advance(1.0);
    double q2 = 0;
    j.sample(q2, qd);
    EXPECT_EQ(q2, q);
    EXPECT_EQ(qd, 0.0);
    OwnJointParams f = p;
    f.coulomb = 2.0;
    OwnJoint s(f);
    s.actuate(true, false, 1.5);  // below the Coulomb friction: sticks
    s.advance(1.0);
    s.sample(q, qd);
    EXPECT_EQ(q, 0.0);
    EXPECT_EQ(qd, 0.0);
}

TEST(SegmentJoint, DrivesTheVirtualArmsSlot) {
    const std::string name = "vdc-test-drive-" + std::to_string(::getpid());
    auto seg = drv::sim::SharedSegment::create(name, 2, 0.001, drv::sim::ClockMode::realtime);
    auto& h = seg.segment().header;
    h.heartbeat_ns.store(rt::now_ns());
    h.running.store(1);
    auto& slot = seg.segment().slots[1];
    drv::sim::write_state(slot, {7, 0.75, -0.25, 0.0});
    SegmentJoint j(name, 1);
    double q = 0, qd = 0;
    ASSERT_TRUE(j.sample(q, qd));
    EXPECT_EQ(q, 0.75);
    EXPECT_EQ(qd, -0.25);
    EXPECT_EQ(slot.brake.load(), 1u);
    j.actuate(true, false, 3.5);
    EXPECT_EQ(slot.enabled.load(), 1u);
    EXPECT_EQ(slot.brake.load(), 0u);
    EXPECT_EQ(slot.torque.load(), 3.5);
    j.actuate(true, true, 3.5);
    EXPECT_EQ(slot.brake.load(), 1u);
    EXPECT_EQ(slot.torque.load(), 0.0);
    j.actuate(false, true, 3.5);
    EXPECT_EQ(slot.enabled.load(), 0u);
}
