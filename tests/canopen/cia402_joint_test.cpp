// Cia402Joint against the simulated drive in process (DriveDevice behind an in-process
// transport, on the real clock): configuration, the power state machine to operation enabled,
// torque reaching the joint scaled each SYNC, positions in rad, faults (EMCY, statusword,
// heartbeat loss) and fault reset, quick stop, disable at once, halt for the brake, the URI,
// and no allocation in the cycle.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <numbers>
#include <vector>

#include "drive_device.hpp"
#include "joint_model.hpp"
#include "vdcbus/canopen/cia402.hpp"
#include "vdcbus/canopen/cia402_pdo.hpp"
#include "vdcbus/canopen/cob_id.hpp"
#include "vdcbus/canopen/nmt.hpp"
#include "vdcbus/drivers/cia402_joint.hpp"
#include "vdcbus/drivers/joint_error.hpp"
#include "vdcbus/drivers/joint_factory.hpp"
#include "vdcbus/rt/allocation_guard.hpp"
#include "vdcbus/rt/clock.hpp"

using namespace vdc;
using namespace vdc::drv;
namespace co = vdc::canopen;
namespace c4 = vdc::canopen::cia402;
using vdc::drive_sim::DriveConfig;
using vdc::drive_sim::DriveDevice;

namespace {

constexpr std::uint8_t kNode = 7;
constexpr std::int64_t kMs = 1'000'000;

struct RecordingJoint final : drive_sim::JointModel {
    double q = 0.0, qd = 0.0, torque = 0.0;
    bool power = false, brake = true;
    std::uint64_t actuations = 0;
    void advance(double) noexcept override {}
    bool sample(double& p, double& v) noexcept override {
        p = q;
        v = qd;
        return true;
    }
    void actuate(bool pw, bool br, double t) noexcept override {
        power = pw;
        brake = br;
        torque = pw && !br ? t : 0.0;
        ++actuations;
    }
    double applied_torque() const noexcept override { return torque; }
};

// The drive at the other end of an in-process wire: frames sent are handed to the device at
// once, its answers queue for receive(). Preallocated: no allocation per frame.
class DriveBus final : public Transport {
public:
    explicit DriveBus(DriveDevice& d) : dev_(d) { sent.reserve(1 << 16); }
    bool connected = true;  // false: the cable is out (frames lost both ways)
    std::vector<co::Frame> sent;

    Status send(const Address& a, std::span<const std::uint8_t> p) noexcept override {
        co::Frame f;
        f.id = a.can_id;
        f.len = static_cast<std::uint8_t>(p.size());
        std::copy(p.begin(), p.end(), f.data.begin());
        if (sent.size() < sent.capacity()) sent.push_back(f);
        ++c_.sent;
        if (!connected) return Status::ok;
        drive_sim::Outbox out;
        dev_.on_frame(f, rt::now_ns(), out);
        queue(out);
        return Status::ok;
    }
    Status receive(std::span<std::uint8_t> buf, MonoNs deadline, Received& r) noexcept override {
        for (;;) {
            if (try_receive(buf, r) == Status::ok) return Status::ok;
            if (rt::now_ns() >= deadline) return Status::timed_out;
            rt::sleep_until_ns(std::min<MonoNs>(deadline, rt::now_ns() + 200'000));
        }
    }
    Status try_receive(std::span<std::uint8_t> buf, Received& r) noexcept override {
        pump();
        if (head_ == tail_) return Status::timed_out;
        const co::Frame& f = ring_[head_ % ring_.size()];
        ++head_;
        std::copy(f.data.begin(), f.data.begin() + f.len, buf.begin());
        r = Received{};
        r.length = r.wire_length = f.len;
        r.source.can_id = f.id;
        r.kernel_monotonic_ns = rt::now_ns();
        ++c_.received;
        return Status::ok;
    }
    std::size_t drain() noexcept override {
        const std::size_t n = tail_ - head_;
        head_ = tail_;
        return n;
    }
    Counters counters() noexcept override { return c_; }
    std::size_t max_payload() const noexcept override { return 8; }
    Address local_address() const noexcept override { return {}; }
    int last_errno() const noexcept override { return 0; }

    // Frames the host sent with this COB-ID, in order.
    std::vector<co::Frame> sent_with(std::uint32_t id) const {
        std::vector<co::Frame> out;
        for (const auto& f : sent)
            if (f.id == id) out.push_back(f);
        return out;
    }

private:
    void pump() noexcept {
        if (!connected) return;
        drive_sim::Outbox out;
        dev_.poll(rt::now_ns(), out);
        queue(out);
    }
    void queue(const drive_sim::Outbox& out) noexcept {
        if (!connected) return;
        for (std::size_t i = 0; i < out.size; ++i)
            if (tail_ - head_ < ring_.size()) ring_[tail_++ % ring_.size()] = out.frames[i];
    }
    DriveDevice& dev_;
    std::array<co::Frame, 256> ring_{};
    std::size_t head_ = 0, tail_ = 0;
    Counters c_{};
};

Cia402Params params() {
    Cia402Params p;
    p.interface = "inproc";
    p.node = kNode;
    p.heartbeat_timeout_ns = 60 * kMs;
    p.heartbeat_producer_ms = 10;
    p.boot_timeout_ns = 300 * kMs;
    p.enable_timeout_ns = 300 * kMs;
    p.fault_reset_hold_ns = 20 * kMs;
    p.scaling.gear_ratio = 100;  // the simulator's; counts and rated torque come from the drive
    return p;
}

struct Rig {
    RecordingJoint joint;
    DriveConfig cfg;
    std::unique_ptr<DriveDevice> drive;
    DriveBus* bus = nullptr;
    std::unique_ptr<Cia402Joint> hw;

    explicit Rig(Cia402Params p = params(), DriveConfig c = {}) : cfg(c) {
        cfg.node = kNode;
        drive = std::make_unique<DriveDevice>(cfg, joint);
        auto t = std::make_unique<DriveBus>(*drive);
        bus = t.get();
        drive_sim::Outbox out;
        drive->power_on(rt::now_ns(), out);  // its boot-up is lost: the host resets it anyway
        hw = std::make_unique<Cia402Joint>(std::move(t), p);
    }
    // One daemon cycle: read, then a torque command if given; 1 ms period.
    bool cycle(JointReading& r, const double* torque = nullptr) {
        const bool ok = hw->read(r);
        if (torque) hw->command_torque(*torque);
        rt::sleep_until_ns(rt::now_ns() + kMs);
        return ok;
    }
    int cycles_until(c4::State s, int max = 200, double torque = 0.0) {
        JointReading r;
        for (int i = 0; i < max; ++i) {
            if (drive->power_state() == s) return i;
            cycle(r, &torque);
        }
        return -1;
    }
    void enable() {
        ASSERT_TRUE(hw->enable());
        ASSERT_GE(cycles_until(c4::State::operation_enabled), 0);
        JointReading r;
        cycle(r);  // the statusword of operation enabled reaches the host
    }
};

}  // namespace

TEST(Cia402Joint, ConfiguresTheDrive) {
    Rig rig;
    const auto& od = rig.drive->dictionary();
    EXPECT_EQ(rig.drive->nmt_state(), co::NmtState::operational);
    EXPECT_EQ(od.get_signed(c4::obj::modes_display, 0), 10);
    EXPECT_EQ(od.get(0x1017, 0), 10u);
    EXPECT_EQ(od.get(0x1600, 0), 2u);
    EXPECT_EQ(od.get(0x1600, 1), 0x60400010u);
    EXPECT_EQ(od.get(0x1600, 2), 0x60710010u);
    EXPECT_EQ(od.get(0x1A00, 1), 0x60410010u);
    EXPECT_EQ(od.get(0x1A00, 2), 0x60640020u);
    EXPECT_EQ(od.get(0x1A01, 1), 0x606C0020u);
    EXPECT_EQ(od.get(0x1A01, 2), 0x60770010u);
    EXPECT_EQ(od.get(0x1800, 2), 1u);
    EXPECT_EQ(od.get(0x1400, 1), 0x207u);
    EXPECT_EQ(od.get(0x1400, 2), 255u);  // RPDO1 event-driven: a torque acts when it arrives
    EXPECT_NE(od.get(0x1802, 1) & co::cob::pdo_invalid, 0u);
    EXPECT_NE(od.get(0x1401, 1) & co::cob::pdo_invalid, 0u);
    // The scaling the robot file did not give came from the drive.
    EXPECT_EQ(rig.hw->scaling().counts_per_revolution, 131072);
    EXPECT_DOUBLE_EQ(rig.hw->scaling().rated_torque, 1.27);
    EXPECT_EQ(rig.hw->max_torque_per_mille(), 3000);
    EXPECT_EQ(rig.hw->device_name(), "vdc-drive-sim");
    // The first frame was NMT reset communication; then, after NMT start, one RPDO1 (power
    // off: controlword 0, torque 0) and one SYNC, whose TPDO1 is the sample a module reads
    // before its first cycle.
    EXPECT_EQ(rig.bus->sent.front(), co::make_frame(0x000, {0x82, kNode}));
    ASSERT_GE(rig.bus->sent.size(), 3u);
    const std::size_t n = rig.bus->sent.size();
    EXPECT_EQ(rig.bus->sent[n - 3], co::make_frame(0x000, {0x01, kNode}));
    EXPECT_EQ(rig.bus->sent[n - 2].id, 0x207u);
    EXPECT_EQ(rig.bus->sent[n - 1], co::make_frame(0x080, {}));
    JointReading first;
    EXPECT_TRUE(rig.hw->read(first)) << "no sample before the first cycle";
    EXPECT_EQ(rig.hw->faults(), fault::none);
    EXPECT_EQ(rig.hw->drive_state(), c4::State::switch_on_disabled);
}

TEST(Cia402Joint, EnableRunsShutdownSwitchOnEnableOperation) {
    Rig rig;
    JointReading r;
    rig.cycle(r);
    const std::size_t before = rig.bus->sent_with(0x207).size();
    ASSERT_TRUE(rig.hw->enable());
    const int n = rig.cycles_until(c4::State::operation_enabled);
    // Three SYNCs: the idle cycle's late one and this cycle's, then one more cycle.
    EXPECT_GE(n, 2);
    EXPECT_LE(n, 3);
    const auto rpdos = rig.bus->sent_with(0x207);
    std::vector<std::uint16_t> cws;  // each new controlword once
    for (std::size_t i = before; i < rpdos.size(); ++i) {
        const std::uint16_t cw = c4::decode_rpdo1(rpdos[i])->controlword;
        if (cws.empty() || cws.back() != cw) cws.push_back(cw);
    }
    ASSERT_EQ(cws.size(), 3u);
    EXPECT_EQ(cws[0], 0x0006);
    EXPECT_EQ(cws[1], 0x0007);
    EXPECT_EQ(cws[2] & 0x00FF, 0x000F);
    EXPECT_EQ(cws[2] & 0x0100, 0x0100);  // brake engaged at enable: halt
    // One SYNC per RPDO1 sent with it, one per cycle.
    EXPECT_EQ(rig.hw->counters().syncs, rig.bus->sent_with(0x080).size());
}

TEST(Cia402Joint, TorqueReachesTheJointScaledAtEachSync) {
    Rig rig;
    rig.enable();
    rig.hw->set_brake(false);
    JointReading r;
    const double tau = 2.54;  // 20 per mille of 1.27 N·m through 100:1
    rig.cycle(r, &tau);
    EXPECT_DOUBLE_EQ(rig.joint.torque, 2.54);
    EXPECT_FALSE(rig.joint.brake);
    EXPECT_EQ(c4::decode_rpdo1(rig.bus->sent_with(0x207).back())->target_torque, 20);
    const double neg = -10.0;  // -78.74 per mille -> -79 -> -10.033 N·m
    rig.cycle(r, &neg);
    EXPECT_NEAR(rig.joint.torque, -79 * 0.127, 1e-12);
    for (int i = 0; i < 5; ++i) {
        const double t = 0.5 * i;
        rig.cycle(r, &t);
        EXPECT_NEAR(rig.joint.torque, t, 0.5 * 0.127 + 1e-12) << i;
    }
}

// As the daemon does it: the first torque of an enable goes out while the brake is still on
// (halt), and the brake is let go right after. That torque acts in the same cycle: the brake
// release resends RPDO1 without halt, with its SYNC.
TEST(Cia402Joint, FirstTorqueActsInTheCycleTheBrakeIsReleased) {
    Rig rig;
    rig.enable();
    JointReading r;
    const double tau = 2.54;  // 20 per mille
    ASSERT_TRUE(rig.hw->read(r));
    ASSERT_TRUE(rig.hw->command_torque(tau));
    EXPECT_EQ(rig.joint.torque, 0.0) << "halted: the drive holds with zero torque";
    const std::size_t syncs = rig.bus->sent_with(0x080).size();
    rig.hw->set_brake(false);
    EXPECT_DOUBLE_EQ(rig.joint.torque, 2.54);
    EXPECT_FALSE(rig.joint.brake);
    EXPECT_EQ(rig.bus->sent_with(0x080).size(), syncs + 1);
    EXPECT_EQ(c4::decode_rpdo1(rig.bus->sent_with(0x207).back())->controlword & 0x0100, 0);
    EXPECT_EQ(rig.hw->counters().brake_release_resends, 1u);
    // Releasing it again, or in a cycle whose SYNC has not gone yet, sends nothing extra.
    rig.hw->set_brake(false);
    EXPECT_EQ(rig.bus->sent_with(0x080).size(), syncs + 1);
    rig.cycle(r, &tau);
    EXPECT_EQ(rig.hw->counters().brake_release_resends, 1u);
}

// With the cycle's period (the daemon calls set_cycle_period at configuration): RPDO1 goes
// with the command and acts at once; the SYNC goes on its own, the lead before the next A is
// due (the last A plus a period), so its sample is that young at the next read(); an RPDO1
// goes with the SYNC only while the controlword moves (enabling), not in steady operation.
// 100 ms periods, so a test thread's scheduling gap cannot pass for a due SYNC.
TEST(Cia402Joint, WithAPeriodTheSyncGoesTheLeadBeforeTheNextA) {
    Cia402Params p = params();
    p.sync_lead_ns = 20 * kMs;
    p.heartbeat_timeout_ns = 400 * kMs;
    Rig rig(p);
    constexpr std::int64_t period = 100 * kMs;
    rig.hw->set_cycle_period(period);
    JointReading r;
    // One cycle as the daemon runs it: A (read), D (a command), its wake-ups in between.
    const auto cycle = [&](const double* tau, std::size_t& rpdos_with_sync) {
        const std::int64_t a = rt::now_ns();
        rig.hw->read(r);
        const std::int64_t due = rig.hw->next_poll_ns();
        EXPECT_GE(due, a + period - 20 * kMs);
        EXPECT_LE(due, rt::now_ns() + period - 20 * kMs);
        if (tau) {
            const std::size_t rpdos = rig.bus->sent_with(0x207).size();
            const std::size_t syncs = rig.bus->sent_with(0x080).size();
            rig.hw->command_torque(*tau);
            EXPECT_EQ(rig.bus->sent_with(0x207).size(), rpdos + 1);
            EXPECT_EQ(rig.bus->sent_with(0x080).size(), syncs) << "a SYNC with the command";
        }
        const std::size_t syncs = rig.bus->sent_with(0x080).size();
        rig.hw->poll(false);
        EXPECT_EQ(rig.bus->sent_with(0x080).size(), syncs) << "a SYNC before it was due";
        rt::sleep_until_ns(due);
        const std::size_t rpdos = rig.bus->sent_with(0x207).size();
        rig.hw->poll(false);
        EXPECT_EQ(rig.bus->sent_with(0x080).size(), syncs + 1) << "no SYNC when it was due";
        rpdos_with_sync = rig.bus->sent_with(0x207).size() - rpdos;
        rt::sleep_until_ns(a + period);
    };
    std::size_t with_sync = 0, enabling = 0;
    ASSERT_TRUE(rig.hw->enable());
    for (int i = 0; i < 8 && rig.drive->power_state() != c4::State::operation_enabled; ++i) {
        cycle(nullptr, with_sync);
        enabling += with_sync;
    }
    ASSERT_EQ(rig.drive->power_state(), c4::State::operation_enabled);
    EXPECT_GE(enabling, 3u) << "shutdown, switch on, enable operation: each with a SYNC";
    cycle(nullptr, with_sync);  // its statusword reaches the host
    rig.hw->set_brake(false);
    const double tau = 2.54;  // 20 per mille
    cycle(&tau, with_sync);
    EXPECT_DOUBLE_EQ(rig.joint.torque, 2.54) << "RPDO1 acted on arrival";
    for (int i = 0; i < 3; ++i) {
        const std::uint64_t actuations = rig.joint.actuations;
        cycle(&tau, with_sync);
        EXPECT_EQ(with_sync, 0u) << "steady operation: the SYNC alone";
        EXPECT_EQ(rig.joint.actuations, actuations + 1) << "one actuation per command, none at the SYNC";
    }
    EXPECT_EQ(rig.hw->counters().keepalive_syncs, 0u);
    EXPECT_EQ(rig.hw->faults(), fault::none);
}

TEST(Cia402Joint, DirectionMinusOneOnBothSidesKeepsTheSignAtTheJoint) {
    Cia402Params p = params();
    p.scaling.direction = -1;
    p.scaling.position_offset = 0.5;
    DriveConfig c;
    c.scaling.direction = -1;
    c.scaling.position_offset = 0.5;
    Rig rig(p, c);
    rig.enable();
    rig.hw->set_brake(false);
    JointReading r;
    const double tau = 2.54;
    rig.cycle(r, &tau);
    EXPECT_DOUBLE_EQ(rig.joint.torque, 2.54);
    EXPECT_EQ(c4::decode_rpdo1(rig.bus->sent_with(0x207).back())->target_torque, -20);  // the motor turns the other way
    rig.joint.q = 1.25;
    rig.cycle(r, &tau);
    rig.cycle(r, &tau);
    EXPECT_NEAR(r.position, 1.25, 0.5 * 2 * std::numbers::pi / 13107200 + 1e-12);
}

TEST(Cia402Joint, PositionsAndVelocitiesComeBackInRadians) {
    Rig rig;
    JointReading r;
    const double res = 2 * std::numbers::pi / (131072.0 * 100.0);
    for (double q : {0.0, 0.123456789, -1.5, 3.0}) {
        rig.joint.q = q;
        rig.joint.qd = -0.75 * q;
        rig.cycle(r);
        ASSERT_TRUE(rig.cycle(r));
        EXPECT_NEAR(r.position, q, 0.5 * res + 1e-12) << q;
        EXPECT_TRUE(r.has_velocity);
        EXPECT_NEAR(r.velocity, -0.75 * q, 0.5 * res + 1e-12);
    }
    const std::uint64_t s = r.sample;
    rig.cycle(r);
    EXPECT_GT(r.sample, s);
}

TEST(Cia402Joint, StatuswordFaultIsReportedResetAndEnabledAgain) {
    Rig rig;
    rig.enable();
    // The drive faults; its EMCY is not delivered (dropped here), so only the statusword tells.
    drive_sim::Outbox dropped;
    rig.drive->raise_fault(0x4310, dropped);
    JointReading r;
    rig.cycle(r);
    rig.cycle(r);
    EXPECT_EQ(rig.hw->drive_state(), c4::State::fault);
    EXPECT_NE(rig.hw->faults() & fault::drive_internal, 0u);  // statusword fault, EMCY not seen here
    EXPECT_FALSE(rig.hw->enable());
    const double tau = 1.0;
    EXPECT_FALSE(rig.hw->command_torque(tau));
    rig.hw->clear_faults();
    EXPECT_EQ(rig.hw->faults(), fault::none);  // the reset is under way
    EXPECT_GE(rig.cycles_until(c4::State::switch_on_disabled), 0);
    rig.cycle(r);
    EXPECT_EQ(rig.hw->faults(), fault::none);
    EXPECT_EQ(rig.drive->counters().fault_resets, 1u);
    rig.enable();
    EXPECT_EQ(rig.drive->power_state(), c4::State::operation_enabled);
}

TEST(Cia402Joint, EmcyCodeMapsToItsFaultBit) {
    Rig rig;
    rig.enable();
    // An SDO write to 0x2000 from another client raises the fault; its EMCY reaches the host.
    rig.bus->send(Address{{}, co::cob::sdo_rx(kNode)},
                  co::make_frame(0, {0x2B, 0x00, 0x20, 0x00, 0x10, 0x43, 0, 0}).payload());
    JointReading r;
    rig.cycle(r);
    EXPECT_EQ(rig.hw->last_emcy().error_code, 0x4310);
    EXPECT_NE(rig.hw->faults() & fault::over_temperature, 0u);
    EXPECT_EQ(rig.hw->faults() & fault::drive_internal, 0u);  // the drive said what it was
    rig.cycle(r);
    EXPECT_EQ(rig.hw->drive_state(), c4::State::fault);
    rig.hw->clear_faults();
    EXPECT_GE(rig.cycles_until(c4::State::switch_on_disabled), 0);
    rig.cycle(r);
    EXPECT_EQ(rig.hw->faults(), fault::none);
    EXPECT_EQ(rig.hw->last_emcy().error_code, 0x0000);  // error reset
}

TEST(Cia402Joint, EmcyClassesToFaultBits) {
    EXPECT_EQ(Cia402Joint::fault_bits_of_emcy(0x0000), fault::none);
    EXPECT_EQ(Cia402Joint::fault_bits_of_emcy(0x2310), fault::over_current);
    EXPECT_EQ(Cia402Joint::fault_bits_of_emcy(0x8311), fault::over_current);
    EXPECT_EQ(Cia402Joint::fault_bits_of_emcy(0x4310), fault::over_temperature);
    EXPECT_EQ(Cia402Joint::fault_bits_of_emcy(0x4410), fault::over_temperature);
    EXPECT_EQ(Cia402Joint::fault_bits_of_emcy(0x7305), fault::encoder);
    EXPECT_EQ(Cia402Joint::fault_bits_of_emcy(0x8130), fault::communication);
    EXPECT_EQ(Cia402Joint::fault_bits_of_emcy(0x8100), fault::communication);
    EXPECT_EQ(Cia402Joint::fault_bits_of_emcy(0x8612), fault::position_limit);
    EXPECT_EQ(Cia402Joint::fault_bits_of_emcy(0x8611), fault::drive_internal);
    EXPECT_EQ(Cia402Joint::fault_bits_of_emcy(0x3210), fault::drive_internal);
    EXPECT_EQ(Cia402Joint::fault_bits_of_emcy(0xFF01), fault::drive_internal);
}

TEST(Cia402Joint, HeartbeatLossIsACommunicationFaultWithinTheTimeout) {
    Rig rig;
    rig.enable();
    JointReading r;
    rig.cycle(r);
    EXPECT_EQ(rig.hw->faults(), fault::none);
    rig.bus->connected = false;  // the cable is out
    const std::int64_t lost_at = rt::now_ns();
    std::int64_t seen_at = 0;
    while (rt::now_ns() - lost_at < 500 * kMs) {
        rig.cycle(r);
        if (rig.hw->faults() & fault::communication) {
            seen_at = rt::now_ns();
            break;
        }
    }
    ASSERT_GT(seen_at, 0);
    // Within the consumer time (60 ms) after the last heartbeat (at most 10 ms before the cut),
    // plus a cycle and the project's 20 ms scheduling tolerance.
    EXPECT_LE(seen_at - lost_at, 60 * kMs + 20 * kMs);
    EXPECT_GE(seen_at - lost_at, 60 * kMs - 12 * kMs);
    EXPECT_FALSE(rig.cycle(r));  // no valid sample
    EXPECT_FALSE(rig.hw->enable());
    rig.hw->clear_faults();
    EXPECT_NE(rig.hw->faults() & fault::communication, 0u);  // the cause persists
    rig.bus->connected = true;
    for (int i = 0; i < 30; ++i) rig.cycle(r);
    rig.hw->clear_faults();
    EXPECT_EQ(rig.hw->faults() & fault::communication, 0u);
}

TEST(Cia402Joint, DisableIsAtOnceAndQuickStopStops) {
    Rig rig;
    rig.enable();
    rig.hw->disable();  // no cycle needed
    EXPECT_EQ(rig.drive->power_state(), c4::State::switch_on_disabled);
    EXPECT_FALSE(rig.joint.power);
    EXPECT_FALSE(rig.hw->command_torque(1.0));  // refused: not enabled
    rig.enable();
    rig.hw->quick_stop();
    EXPECT_EQ(rig.drive->power_state(), c4::State::quick_stop_active);
    EXPECT_DOUBLE_EQ(rig.joint.torque, 0.0);
    EXPECT_GE(rig.cycles_until(c4::State::switch_on_disabled, 10), 0);
}

TEST(Cia402Joint, BrakeIsTheHaltBit) {
    Rig rig;
    rig.enable();
    rig.hw->set_brake(false);
    JointReading r;
    const double tau = 5.0;
    rig.cycle(r, &tau);
    EXPECT_GT(rig.joint.torque, 4.9);
    rig.hw->set_brake(true);
    rig.cycle(r, &tau);
    EXPECT_EQ(rig.joint.torque, 0.0);
    EXPECT_TRUE(rig.joint.brake);
    EXPECT_EQ(c4::decode_rpdo1(rig.bus->sent_with(0x207).back())->controlword, 0x010F);
    EXPECT_EQ(rig.drive->power_state(), c4::State::operation_enabled);
}

TEST(Cia402Joint, ACycleWithoutACommandStillSendsOneSync) {
    Rig rig;
    JointReading r;
    rig.cycle(r);
    const std::uint64_t syncs = rig.hw->counters().syncs;
    for (int i = 0; i < 10; ++i) rig.cycle(r);  // reads only
    EXPECT_EQ(rig.hw->counters().syncs, syncs + 10);
    rig.enable();
    const double tau = 1.0;
    rig.cycle(r, &tau);  // the idle cycle before gets its SYNC here, late
    const std::uint64_t s2 = rig.hw->counters().syncs;
    for (int i = 0; i < 10; ++i) rig.cycle(r, &tau);  // read + command
    EXPECT_EQ(rig.hw->counters().syncs, s2 + 10);
}

TEST(Cia402Joint, TheCycleAllocatesNothing) {
    Rig rig;
    rig.enable();
    rig.hw->set_brake(false);
    JointReading r;
    rt::AllocationGuard g;
    for (int i = 0; i < 200; ++i) {
        rig.hw->read(r);
        rig.hw->command_torque(0.01 * i);
        (void)rig.hw->faults();
    }
    rig.hw->set_brake(true);
    rig.hw->disable();
    rig.hw->clear_faults();
    rig.hw->enable();
    EXPECT_EQ(g.allocations(), 0u);
}

TEST(Cia402Joint, OpenErrorsSayWhatFailed) {
    RecordingJoint j;
    DriveConfig c;
    c.node = kNode;
    DriveDevice d(c, j);
    auto t = std::make_unique<DriveBus>(d);
    t->connected = false;
    try {
        Cia402Joint hw(std::move(t), params());
        FAIL() << "opened a drive that does not answer";
    } catch (const JointOpenError& e) {
        EXPECT_NE(std::string(e.what()).find("no boot-up message (0x707) within 300 ms"), std::string::npos) << e.what();
    }
    d.dictionary().set_default(0x1000, 0, 0x00000191);  // a CiA 401 I/O module (survives the reset)
    try {
        Cia402Joint hw(std::make_unique<DriveBus>(d), params());
        FAIL();
    } catch (const JointOpenError& e) {
        EXPECT_NE(std::string(e.what()).find("device type 0x00000191 is not a CiA 402 drive"), std::string::npos)
            << e.what();
    }
}

TEST(Cia402Joint, RatedTorqueOfTheRobotFileWins) {
    Cia402Params p = params();
    p.scaling.rated_torque = 2.0;
    p.scaling.counts_per_revolution = 4096;
    Rig rig(p);
    EXPECT_EQ(rig.hw->scaling().rated_torque, 2.0);
    EXPECT_EQ(rig.hw->scaling().counts_per_revolution, 4096);
}

TEST(Cia402Uri, ArgumentsAndTheirRanges) {
    const Cia402Params p = parse_cia402_args("can0:5");
    EXPECT_EQ(p.interface, "can0");
    EXPECT_EQ(p.node, 5);
    EXPECT_EQ(p.heartbeat_timeout_ns, 100 * kMs);
    const Cia402Params q = parse_cia402_args("vcan1:127:heartbeat_timeout_ms=250:heartbeat_ms=50:sdo_timeout_ms=20");
    EXPECT_EQ(q.node, 127);
    EXPECT_EQ(q.heartbeat_timeout_ns, 250 * kMs);
    EXPECT_EQ(q.heartbeat_producer_ms, 50);
    EXPECT_EQ(q.sdo_timeout_ns, 20 * kMs);
    EXPECT_EQ(p.sync_lead_ns, 0);  // a quarter period
    EXPECT_EQ(parse_cia402_args("can0:5:sync_lead_us=250").sync_lead_ns, 250'000);
    const auto msg = [](const char* a) {
        try {
            parse_cia402_args(a);
        } catch (const JointUriError& e) {
            return std::string(e.what());
        }
        return std::string("no error");
    };
    EXPECT_NE(msg("can0").find("cia402:IFACE:NODE_ID"), std::string::npos);
    EXPECT_NE(msg("can0:0").find("node id '0' must be an integer 1..127"), std::string::npos);
    EXPECT_NE(msg("can0:128").find("1..127"), std::string::npos);
    EXPECT_NE(msg("can0:5x").find("node id"), std::string::npos);
    EXPECT_NE(msg("can0:5:speed=1").find("unknown option 'speed=1'"), std::string::npos);
    EXPECT_NE(msg("can0:5:heartbeat_timeout_ms=0").find("1..60000"), std::string::npos);
    EXPECT_NE(msg("can0:5:heartbeat_ms=100").find("must be below heartbeat_timeout_ms"), std::string::npos);
    EXPECT_NE(msg("averyveryverylongname:5").find("longer than 15"), std::string::npos);
    EXPECT_NE(msg("can0:5:sync_lead_us=0").find("sync_lead_us '0' must be an integer 1..1000000"), std::string::npos);
}

TEST(Cia402Uri, RegisteredWithTheJointFactory) {
    EXPECT_TRUE(joint_scheme_registered("cia402"));
    ModuleDescriptor d;
    const JointContext ctx{3, d};
    try {
        make_joint("cia402:can0:200", ctx);
        FAIL();
    } catch (const JointUriError& e) {
        EXPECT_NE(std::string(e.what()).find("joint 'cia402:can0:200': cia402: node id '200'"), std::string::npos)
            << e.what();
    }
    // A well-formed URI on an interface that does not exist cannot be opened.
    EXPECT_THROW(make_joint("cia402:nosuchcan9:3", ctx), JointOpenError);
}
