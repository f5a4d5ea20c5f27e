// CANopen on vcan (label can), run by tools/uml/run-can-tests.sh: natively where the host has
// vcan, else inside User-Mode Linux. vdc-drive-sim runs as a child process on the classic-CAN
// interface (VDC_CAN_CLASSIC_IF); the tests talk to it with the SDO client, with Cia402Joint,
// and with candump/cansend from can-utils, and assert frames by their bytes.
#include <gtest/gtest.h>
#include <linux/can.h>
#include <linux/can/error.h>
#include <fcntl.h>
#include <net/if.h>
#include <signal.h>
#include <spawn.h>
#include <sys/mount.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>
#include <functional>
#include <memory>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <numbers>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "vdcbus/canopen/can_port.hpp"
#include "vdcbus/canopen/cia402.hpp"
#include "vdcbus/canopen/cob_id.hpp"
#include "vdcbus/canopen/emcy.hpp"
#include "vdcbus/canopen/sdo_abort.hpp"
#include "vdcbus/canopen/si_scaling.hpp"
#include "vdcbus/drivers/cia402_joint.hpp"
#include "vdcbus/drivers/shared_segment.hpp"
#include "vdcbus/rt/clock.hpp"

extern char** environ;

using namespace vdc;
using namespace vdc::drv;
namespace co = vdc::canopen;
namespace c4 = vdc::canopen::cia402;

namespace {

constexpr std::int64_t kMs = 1'000'000;

std::string env_or(const char* name, const char* dflt) {
    const char* v = std::getenv(name);
    return v && *v ? v : dflt;
}
const std::string kIf = env_or("VDC_CAN_CLASSIC_IF", "vcan1");
const std::string kDriveSim = VDC_DRIVE_SIM;
const std::string kTmp = env_or("TMPDIR", "/tmp");

void sleep_ms(int ms) { rt::sleep_until_ns(rt::now_ns() + ms * kMs); }

// A child process (posix_spawn), its output in a file; SIGTERM and reaped when it goes.
class Child {
public:
    Child(std::vector<std::string> argv, const std::string& log) : log_(log) {
        posix_spawn_file_actions_t fa;
        posix_spawn_file_actions_init(&fa);
        posix_spawn_file_actions_addopen(&fa, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
        posix_spawn_file_actions_adddup2(&fa, 1, 2);
        std::vector<char*> a;
        for (auto& s : argv) a.push_back(s.data());
        a.push_back(nullptr);
        const int rc = posix_spawnp(&pid_, a[0], &fa, nullptr, a.data(), environ);
        posix_spawn_file_actions_destroy(&fa);
        if (rc != 0) {
            pid_ = -1;
            ADD_FAILURE() << "cannot start " << argv[0] << ": " << std::strerror(rc);
        }
    }
    ~Child() { stop(SIGTERM); }
    Child(const Child&) = delete;
    Child& operator=(const Child&) = delete;
    // Signal it and wait for it; its exit status (or 128 + signal).
    int stop(int sig) {
        if (pid_ <= 0) return status_;
        ::kill(pid_, sig);
        int st = 0;
        ::waitpid(pid_, &st, 0);
        pid_ = -1;
        status_ = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
        return status_;
    }
    pid_t pid() const noexcept { return pid_; }
    std::string output() const {
        std::ifstream f(log_);
        std::stringstream s;
        s << f.rdbuf();
        return s.str();
    }

private:
    std::string log_;
    pid_t pid_ = -1;
    int status_ = -1;
};

int run(const std::vector<std::string>& argv) {
    std::vector<std::string> a = argv;
    std::vector<char*> p;
    for (auto& s : a) p.push_back(s.data());
    p.push_back(nullptr);
    pid_t pid = 0;
    if (posix_spawnp(&pid, p[0], nullptr, nullptr, p.data(), environ) != 0) return -1;
    int st = 0;
    ::waitpid(pid, &st, 0);
    return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

void cansend(const std::string& frame) { ASSERT_EQ(run({"cansend", kIf, frame}), 0) << "cansend " << frame; }

std::string path(const std::string& name) { return kTmp + "/vdc-canopen-" + std::to_string(::getpid()) + "-" + name; }

// vdc-drive-sim for node `node` with extra options; construction waits for its boot-up.
class DriveSim {
public:
    DriveSim(unsigned node, std::vector<std::string> extra = {}) : node_(node), json_(path("drive" + std::to_string(node) + ".json")) {
        CanTransport watch(co::classic_can_config(kIf, {{co::cob::heartbeat(static_cast<std::uint8_t>(node)), CAN_SFF_MASK}}));
        std::vector<std::string> argv = {kDriveSim, "--interface", kIf, "--node", std::to_string(node), "--json", json_};
        argv.insert(argv.end(), extra.begin(), extra.end());
        child_ = std::make_unique<Child>(argv, path("drive" + std::to_string(node) + ".log"));
        co::Frame f;
        const std::int64_t deadline = rt::now_ns() + 10'000 * kMs;
        while (co::receive_frame(watch, deadline, f) == Status::ok)
            if (f.len == 1 && f.data[0] == 0x00) {
                booted_ = true;
                break;
            }
        EXPECT_TRUE(booted_) << "vdc-drive-sim sent no boot-up; its output:\n" << child_->output();
    }
    bool booted() const noexcept { return booted_; }
    Child& child() noexcept { return *child_; }
    // Stops it (SIGTERM) and returns its JSON report.
    std::string finish() {
        EXPECT_EQ(child_->stop(SIGTERM), 0) << child_->output();
        std::ifstream f(json_);
        std::stringstream s;
        s << f.rdbuf();
        return s.str();
    }

private:
    unsigned node_;
    std::string json_;
    std::unique_ptr<Child> child_;
    bool booted_ = false;
};

// candump -L of the interface while it lives; lines() after stop().
class Candump {
public:
    Candump() : file_(path("candump" + std::to_string(++count_) + ".log")), child_({"candump", "-L", kIf}, file_) {
        sleep_ms(200);  // candump has bound its socket
    }
    std::vector<std::string> stop() {
        sleep_ms(100);
        child_.stop(SIGINT);
        std::ifstream f(file_);
        std::vector<std::string> out;
        for (std::string l; std::getline(f, l);) {
            // "(1700000000.123456) vcan1 705#00" -> "705#00"
            const std::size_t sp = l.rfind(' ');
            if (sp != std::string::npos) out.push_back(l.substr(sp + 1));
        }
        return out;
    }

private:
    static inline int count_ = 0;
    std::string file_;
    Child child_;
};

std::size_t find_line(const std::vector<std::string>& lines, const std::string& what, std::size_t from = 0) {
    for (std::size_t i = from; i < lines.size(); ++i)
        if (lines[i] == what) return i;
    return std::string::npos;
}
std::size_t find_prefix(const std::vector<std::string>& lines, const std::string& what, std::size_t from = 0) {
    for (std::size_t i = from; i < lines.size(); ++i)
        if (lines[i].rfind(what, 0) == 0) return i;
    return std::string::npos;
}
std::string joined(const std::vector<std::string>& lines) {
    std::string s;
    for (const auto& l : lines) s += l + "\n";
    return s;
}

Cia402Params joint_params(unsigned node) {
    Cia402Params p;
    p.interface = kIf;
    p.node = static_cast<std::uint8_t>(node);
    p.scaling.gear_ratio = 100;  // vdc-drive-sim's default; counts and rated torque come from the drive
    p.heartbeat_producer_ms = 20;
    p.heartbeat_timeout_ns = 100 * kMs;
    p.boot_timeout_ns = 5000 * kMs;
    p.sdo_timeout_ns = 500 * kMs;  // UML is slower than a drive
    p.enable_timeout_ns = 2000 * kMs;
    return p;
}

// The daemon's cycle: read, command, 5 ms period.
struct Cycler {
    explicit Cycler(Cia402Joint& j) : hw(j) {}
    Cia402Joint& hw;
    JointReading r;
    bool cycle(const double* torque = nullptr) {
        const bool ok = hw.read(r);
        if (torque) hw.command_torque(*torque);
        sleep_ms(5);
        return ok;
    }
    bool until(const std::function<bool()>& done, int max_cycles = 400, double torque = 0.0) {
        for (int i = 0; i < max_cycles; ++i) {
            if (done()) return true;
            cycle(&torque);
        }
        return done();
    }
};

// UML's devtmpfs has no /dev/shm: give it one, so the virtual arm's segment can live there.
void ensure_dev_shm() {
    struct stat st {};
    if (::stat("/dev/shm", &st) == 0) return;
    ::mkdir("/dev/shm", 01777);
    ASSERT_EQ(::mount("tmpfs", "/dev/shm", "tmpfs", 0, "mode=1777"), 0) << std::strerror(errno);
}

}  // namespace

TEST(CanopenCan, SdoClientAgainstTheDriveSim) {
    DriveSim sim(10);
    ASSERT_TRUE(sim.booted());
    CanTransport bus(co::classic_can_config(kIf, co::host_filters(10)));
    co::BlockingSdo sdo(bus, 10, 500 * kMs);
    EXPECT_EQ(sdo.read_u32(0x1000, 0), 0x00020192u);
    EXPECT_EQ(sdo.read_string(0x1008, 0), "vdc-drive-sim");  // 13 bytes: segmented
    EXPECT_EQ(sdo.read_u32(0x1018, 0), 4u);
    EXPECT_EQ(sdo.read_u32(0x1018, 2), 0x402u);
    EXPECT_EQ(sdo.read_u32(0x6076, 0), 1270u);
    sdo.write(0x1017, 0, 250, 2);
    EXPECT_EQ(sdo.read_u32(0x1017, 0), 250u);
    const std::string text = "segmented download over vcan, 41 bytes!!";
    ASSERT_EQ(sdo.download(0x2001, 0, {reinterpret_cast<const std::uint8_t*>(text.data()), text.size()}), 0u);
    EXPECT_EQ(sdo.read_string(0x2001, 0), text);
    std::vector<std::uint8_t> d;
    EXPECT_EQ(sdo.upload(0x6098, 0, d), co::abort_code::no_object);
    EXPECT_EQ(sdo.upload(0x1018, 5, d), co::abort_code::no_sub_index);
    const std::uint8_t four[4] = {1, 2, 3, 4};
    EXPECT_EQ(sdo.download(0x1000, 0, four), co::abort_code::write_read_only);
    EXPECT_EQ(sdo.download(0x1017, 0, four), co::abort_code::length_mismatch);
    const std::uint8_t eight = 8;
    EXPECT_EQ(sdo.download(0x6060, 0, {&eight, 1}), co::abort_code::invalid_value);
    try {
        sdo.read_u32(0x6098, 0);
        FAIL();
    } catch (const co::SdoError& e) {
        EXPECT_STREQ(e.what(), "node 10: SDO read 0x6098:00 aborted: 0x06020000 object does not exist in the object "
                               "dictionary");
    }
    // A node nobody is: the client's timeout.
    CanTransport bus99(co::classic_can_config(kIf, co::host_filters(99)));
    co::BlockingSdo nobody(bus99, 99, 100 * kMs);
    const std::int64_t t0 = rt::now_ns();
    EXPECT_EQ(nobody.upload(0x1000, 0, d), co::abort_code::timeout);
    EXPECT_GE(rt::now_ns() - t0, 100 * kMs);

    // A toggle error of the client, by hand: the server aborts with 0x05030000.
    ASSERT_EQ(co::send_frame(bus, co::make_frame(0x60A, {0x40, 0x08, 0x10, 0x00, 0, 0, 0, 0})), Status::ok);
    co::Frame f;
    ASSERT_EQ(co::receive_frame(bus, rt::now_ns() + 1000 * kMs, f), Status::ok);
    EXPECT_EQ(f, co::make_frame(0x58A, {0x41, 0x08, 0x10, 0x00, 13, 0, 0, 0}));
    ASSERT_EQ(co::send_frame(bus, co::make_frame(0x60A, {0x70, 0, 0, 0, 0, 0, 0, 0})), Status::ok);
    ASSERT_EQ(co::receive_frame(bus, rt::now_ns() + 1000 * kMs, f), Status::ok);
    EXPECT_EQ(f, co::make_frame(0x58A, {0x80, 0x08, 0x10, 0x00, 0x00, 0x00, 0x03, 0x05}));

    const std::string report = sim.finish();
    EXPECT_NE(report.find("\"aborts_sent\": 7"), std::string::npos) << report;
}

TEST(CanopenCan, JointConfiguresAndEnablesTheDrive) {
    DriveSim sim(11);
    ASSERT_TRUE(sim.booted());
    Candump dump;
    {
        Cia402Joint hw(joint_params(11));
        EXPECT_EQ(hw.device_name(), "vdc-drive-sim");
        EXPECT_EQ(hw.scaling().counts_per_revolution, 131072);
        EXPECT_DOUBLE_EQ(hw.scaling().rated_torque, 1.27);
        Cycler c(hw);
        c.cycle();
        EXPECT_EQ(hw.drive_state(), c4::State::switch_on_disabled);
        ASSERT_TRUE(hw.enable());
        ASSERT_TRUE(c.until([&] { return hw.drive_state() == c4::State::operation_enabled; }))
            << c4::to_string(hw.drive_state());
        EXPECT_EQ(hw.statusword() & 0x6F, 0x27);
        EXPECT_EQ(hw.faults(), fault::none);
        EXPECT_EQ(hw.sequencer().progress(), c4::Progress::reached);
        // The daemon watches the socket until the period is known; then the driver drains it
        // at A and at its SYNC, and asks for no wake-up per frame.
        EXPECT_EQ(hw.wait_fd(), hw.transport().wait_fd());
        EXPECT_GE(hw.wait_fd(), 0);
        hw.set_cycle_period(10'000'000);
        EXPECT_EQ(hw.wait_fd(), -1);
    }
    const auto lines = dump.stop();
    // The configuration, as can-utils see it (node 11 = 0x0B).
    const std::size_t reset = find_line(lines, "000#820B");
    ASSERT_NE(reset, std::string::npos) << joined(lines);
    const std::size_t boot = find_line(lines, "70B#00", reset);
    EXPECT_NE(boot, std::string::npos);
    EXPECT_NE(find_line(lines, "60B#4000100000000000", boot), std::string::npos);  // read 0x1000
    EXPECT_NE(find_line(lines, "58B#4300100092010200", boot), std::string::npos);
    EXPECT_NE(find_line(lines, "60B#2F6060000A000000", boot), std::string::npos);  // 0x6060 = 10
    EXPECT_NE(find_line(lines, "60B#2300160110004060", boot), std::string::npos);  // RPDO1 entry 1 = 0x60400010
    EXPECT_NE(find_line(lines, "60B#230014010B020000", boot), std::string::npos);  // RPDO1 valid on 0x20B
    const std::size_t start = find_line(lines, "000#010B", boot);
    ASSERT_NE(start, std::string::npos);
    EXPECT_NE(find_line(lines, "70B#05", start), std::string::npos);
    const std::size_t shutdown = find_line(lines, "20B#06000000", start);  // shutdown
    EXPECT_NE(shutdown, std::string::npos) << joined(lines);
    EXPECT_NE(find_prefix(lines, "080#", start), std::string::npos);
    EXPECT_NE(find_line(lines, "20B#0F010000", shutdown), std::string::npos);  // enable operation + halt
    EXPECT_NE(find_prefix(lines, "18B#3706", shutdown), std::string::npos);   // operation enabled, halted (bit 10)
    EXPECT_NE(find_line(lines, "000#800B"), std::string::npos);  // enter pre-operational at the end
}

TEST(CanopenCan, TorqueAndPositionThroughTheVirtualArmSegment) {
    ensure_dev_shm();
    const std::string shm = "vdc-canopen-test-" + std::to_string(::getpid());
    auto seg = sim::SharedSegment::create(shm, 3, 0.001, sim::ClockMode::realtime);
    auto& h = seg.segment().header;
    std::atomic<bool> alive{true};
    h.heartbeat_ns.store(rt::now_ns());
    h.running.store(1);
    std::thread heartbeat([&] {
        while (alive) {
            h.heartbeat_ns.store(rt::now_ns());
            sleep_ms(20);
        }
    });
    auto& slot = seg.segment().slots[1];  // module 2
    sim::write_state(slot, {1, 0.0, 0.0, 0.0});
    DriveSim drive(12, {"--segment", shm, "--module", "2", "--direction", "-1", "--position-offset", "0.3"});
    ASSERT_TRUE(drive.booted());
    {
        Cia402Params p = joint_params(12);
        p.scaling.direction = -1;
        p.scaling.position_offset = 0.3;
        Cia402Joint hw(p);
        Cycler c(hw);
        ASSERT_TRUE(hw.enable());
        ASSERT_TRUE(c.until([&] { return hw.drive_state() == c4::State::operation_enabled; }));
        EXPECT_EQ(slot.enabled.load(), 1u);
        EXPECT_EQ(slot.brake.load(), 1u);  // halt until the brake is released
        hw.set_brake(false);
        const co::Cia402Scaling& s = hw.scaling();
        for (const double tau : {2.54, -2.54, 10.0, -37.5, 0.0, 100.0}) {
            const double expected = co::torque_nm(s, co::torque_per_mille(s, tau));
            // Each SYNC carries the torque of its cycle; the drive applies it at the SYNC.
            c.cycle(&tau);
            c.cycle(&tau);
            EXPECT_EQ(slot.brake.load(), 0u);
            EXPECT_DOUBLE_EQ(slot.torque.load(), expected) << tau;
            EXPECT_NEAR(slot.torque.load(), tau, 0.5 * co::torque_resolution(s) + 1e-12);
        }
        const std::uint64_t commands = slot.command_count.load();
        for (int i = 0; i < 10; ++i) {
            const double t = 1.0;
            c.cycle(&t);
        }
        EXPECT_GE(slot.command_count.load() - commands, 10u);  // one per SYNC
        const double res = co::position_resolution(s);
        for (const double q : {0.3, 1.2345678, -2.5, 0.3 + 1e-7}) {
            sim::write_state(slot, {5, q, 0.5 * q, 0.0});
            c.cycle();
            c.cycle();
            ASSERT_TRUE(c.cycle());
            EXPECT_NEAR(c.r.position, q, 0.5 * res + 1e-12) << q;
            EXPECT_TRUE(c.r.has_velocity);
            EXPECT_NEAR(c.r.velocity, 0.5 * q, 0.5 * res + 1e-12);
        }
        hw.set_brake(true);
        const double t = 5.0;
        c.cycle(&t);
        c.cycle(&t);
        EXPECT_EQ(slot.brake.load(), 1u);
        EXPECT_EQ(slot.torque.load(), 0.0);
        hw.disable();
        c.cycle();
        c.cycle();
        EXPECT_EQ(slot.enabled.load(), 0u);
    }
    drive.finish();
    alive = false;
    heartbeat.join();
}

TEST(CanopenCan, EmcyFaultThenFaultReset) {
    DriveSim sim(13);
    ASSERT_TRUE(sim.booted());
    Candump dump;
    Cia402Joint hw(joint_params(13));
    Cycler c(hw);
    ASSERT_TRUE(hw.enable());
    ASSERT_TRUE(c.until([&] { return hw.drive_state() == c4::State::operation_enabled; }));
    // Someone writes 0x4310 to the drive's 0x2000 with cansend: it faults.
    cansend("60D#2B00200010430000");
    ASSERT_TRUE(c.until([&] { return (hw.faults() & fault::over_temperature) != 0; }, 100)) << hw.faults();
    EXPECT_EQ(hw.last_emcy().error_code, 0x4310);
    EXPECT_EQ(hw.last_emcy().error_register, 0x09);  // generic + temperature
    ASSERT_TRUE(c.until([&] { return hw.drive_state() == c4::State::fault; }, 100));
    EXPECT_FALSE(hw.enable());
    EXPECT_FALSE(hw.command_torque(1.0));
    hw.clear_faults();
    EXPECT_EQ(hw.faults(), fault::none);
    ASSERT_TRUE(c.until([&] { return hw.drive_state() == c4::State::switch_on_disabled; }, 200));
    c.cycle();
    EXPECT_EQ(hw.faults(), fault::none);
    EXPECT_EQ(hw.last_emcy().error_code, 0x0000);
    ASSERT_TRUE(hw.enable());
    ASSERT_TRUE(c.until([&] { return hw.drive_state() == c4::State::operation_enabled; }));
    const auto lines = dump.stop();
    // The EMCY frames by their bytes: code 0x4310, register 0x09, then the error reset.
    const std::size_t e = find_prefix(lines, "08D#104309");
    ASSERT_NE(e, std::string::npos) << joined(lines);
    EXPECT_NE(find_prefix(lines, "20D#8000", e), std::string::npos);  // fault reset (bit 7)
    EXPECT_NE(find_prefix(lines, "08D#000000", e), std::string::npos);
}

TEST(CanopenCan, QuickStopEndsInSwitchOnDisabled) {
    DriveSim sim(14);
    ASSERT_TRUE(sim.booted());
    Cia402Joint hw(joint_params(14));
    Cycler c(hw);
    ASSERT_TRUE(hw.enable());
    ASSERT_TRUE(c.until([&] { return hw.drive_state() == c4::State::operation_enabled; }));
    hw.quick_stop();
    bool saw_quick_stop = false;
    ASSERT_TRUE(c.until(
        [&] {
            saw_quick_stop |= hw.drive_state() == c4::State::quick_stop_active;
            return hw.drive_state() == c4::State::switch_on_disabled;
        },
        100));
    EXPECT_TRUE(saw_quick_stop);
    EXPECT_EQ(hw.faults(), fault::none);
}

TEST(CanopenCan, HeartbeatLossIsACommunicationFaultWithinTheConsumerTime) {
    DriveSim sim(15);
    ASSERT_TRUE(sim.booted());
    Cia402Joint hw(joint_params(15));
    Cycler c(hw);
    ASSERT_TRUE(hw.enable());
    ASSERT_TRUE(c.until([&] { return hw.drive_state() == c4::State::operation_enabled; }));
    c.cycle();
    ASSERT_EQ(hw.faults(), fault::none);
    ::kill(sim.child().pid(), SIGSTOP);  // the drive is gone
    const std::int64_t stopped = rt::now_ns();
    ASSERT_TRUE(c.until([&] { return (hw.faults() & fault::communication) != 0; }, 200));
    const std::int64_t took = rt::now_ns() - stopped;
    // The last heartbeat came at most 20 ms (the producer time) before the stop; the consumer
    // time is 100 ms; a 5 ms cycle and the 20 ms scheduling tolerance on top.
    EXPECT_GE(took, 100 * kMs - 20 * kMs - 5 * kMs);
    EXPECT_LE(took, 100 * kMs + 5 * kMs + 20 * kMs);
    EXPECT_FALSE(c.cycle());
    ::kill(sim.child().pid(), SIGCONT);
    ASSERT_TRUE(c.until(
        [&] {
            hw.clear_faults();
            return (hw.faults() & fault::communication) == 0;
        },
        200));
}

TEST(CanopenCan, LoweredMaxTorqueTripsExcessTorque) {
    DriveSim sim(16, {"--over-torque-cycles", "3"});
    ASSERT_TRUE(sim.booted());
    Cia402Joint hw(joint_params(16));
    Cycler c(hw);
    ASSERT_TRUE(hw.enable());
    ASSERT_TRUE(c.until([&] { return hw.drive_state() == c4::State::operation_enabled; }));
    hw.set_brake(false);
    // 0x6072 lowered to 100 per mille behind the driver's back (it read 3000).
    cansend("610#2B72600064000000");
    ASSERT_TRUE(c.until([&] { return (hw.faults() & fault::over_current) != 0; }, 200, 50.0)) << hw.faults();
    EXPECT_EQ(hw.last_emcy().error_code, 0x8311);
    EXPECT_EQ(hw.last_emcy().error_register, 0x21);
}

TEST(CanopenCan, BusOffIsACommunicationFault) {
    DriveSim sim(17);
    ASSERT_TRUE(sim.booted());
    Cia402Joint hw(joint_params(17));
    Cycler c(hw);
    c.cycle();
    ASSERT_EQ(hw.faults(), fault::none);
    // A controller reporting bus-off (vcan passes error frames to sockets that ask for them).
    const int s = ::socket(AF_CAN, SOCK_RAW, CAN_RAW);
    ASSERT_GE(s, 0);
    sockaddr_can a{};
    a.can_family = AF_CAN;
    a.can_ifindex = static_cast<int>(if_nametoindex(kIf.c_str()));
    ASSERT_EQ(::bind(s, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
    can_frame ef{};
    ef.can_id = CAN_ERR_FLAG | CAN_ERR_BUSOFF;
    ef.len = CAN_ERR_DLC;
    ASSERT_EQ(::write(s, &ef, sizeof ef), static_cast<ssize_t>(sizeof ef));
    ::close(s);
    ASSERT_TRUE(c.until([&] { return (hw.faults() & fault::communication) != 0; }, 50));
    EXPECT_EQ(hw.counters().bus_error_frames, 1u);
    hw.clear_faults();
    EXPECT_EQ(hw.faults(), fault::none);  // a bus that works again
}

TEST(CanopenCan, CanUtilsSeeAndDriveTheSimulator) {
    DriveSim sim(18, {"--heartbeat-ms", "50"});
    ASSERT_TRUE(sim.booted());
    Candump dump;
    cansend("612#4000100000000000");  // SDO read 0x1000
    cansend("612#4018100200000000");  // SDO read 0x1018:02
    cansend("000#0112");              // NMT start node 18
    cansend("212#06000000");          // RPDO1: shutdown
    cansend("080#");
    cansend("212#07000000");          // switch on
    cansend("080#");
    cansend("612#2F6060000A000000");  // 0x6060 = 10
    cansend("212#0F001400");          // enable operation, 20 per mille
    cansend("080#");
    cansend("080#");
    sleep_ms(120);
    const auto lines = dump.stop();
    const std::string all = joined(lines);
    EXPECT_NE(find_line(lines, "592#4300100092010200"), std::string::npos) << all;  // device type
    EXPECT_NE(find_line(lines, "592#4318100202040000"), std::string::npos) << all;  // product code 0x402
    EXPECT_NE(find_line(lines, "592#6060600000000000"), std::string::npos) << all;  // download confirmed
    // TPDO1 after each SYNC: statusword ready to switch on (0x0231), switched on (0x0233),
    // operation enabled following the command (0x1237); position 0 at first.
    const std::size_t t1 = find_line(lines, "192#310200000000");
    ASSERT_NE(t1, std::string::npos) << all;
    const std::size_t t2 = find_line(lines, "192#330200000000", t1);
    ASSERT_NE(t2, std::string::npos) << all;
    const std::size_t t3 = find_prefix(lines, "192#3712", t2);
    ASSERT_NE(t3, std::string::npos) << all;
    // TPDO2 right after: torque actual 20 per mille (0x0014) in bytes 4..5.
    const std::size_t p2 = find_prefix(lines, "292#", t3);
    ASSERT_NE(p2, std::string::npos);
    EXPECT_EQ(lines[p2].substr(lines[p2].size() - 4), "1400") << lines[p2];
    EXPECT_NE(find_line(lines, "712#05"), std::string::npos) << all;  // operational heartbeats
    const std::string report = sim.finish();
    EXPECT_NE(report.find("\"power_state\": \"operation enabled\""), std::string::npos) << report;
    EXPECT_NE(report.find("\"syncs\": 4"), std::string::npos) << report;
}
