// The simulator loop and its clients over real POSIX shared memory, in one process: the
// server runs in a thread, the "module daemons" are SimulatedJoint objects in the test thread.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/mman.h>
#include <time.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <memory>
#include <random>
#include <thread>
#include <vector>

#include "sim_test_robots.hpp"
#include "vdcbus/drivers/simulated_joint.hpp"
#include "vdcbus/drivers/sim_server.hpp"

namespace {

using namespace std::chrono_literals;
using vdc::drv::SimArm;
using vdc::drv::SimArmOptions;
using vdc::drv::SimServer;
using vdc::drv::SimServerOptions;
using vdc::drv::SimulatedJoint;
namespace sim = vdc::drv::sim;

std::string unique_name() {
    static int counter = 0;
    return "vdc-test-sim-" + std::to_string(::getpid()) + "-" + std::to_string(counter++);
}

// Server + thread, stopped and joined on destruction (also when an assertion fails).
struct Rig {
    vdc::RobotDescription robot;
    SimArm arm;
    sim::SharedSegment seg;
    SimServer server;
    std::atomic<bool> stop{false};
    vdc::drv::SimRunSummary summary;
    std::thread thread;

    Rig(const vdc::RobotDescription& r, SimServerOptions so, Eigen::VectorXd q0)
        : robot(r), arm(r, SimArmOptions{so.period_s, 2}),
          seg(sim::SharedSegment::create(unique_name(), static_cast<std::uint32_t>(r.modules.size()), so.period_s,
                                         so.clock)),
          server((arm.set_state(q0, Eigen::VectorXd::Zero(q0.size())), arm), seg, r, so) {
        thread = std::thread([this] { summary = server.run(stop); });
        // Wait until the loop runs so clients see running = 1.
        for (int i = 0; i < 2000 && !seg.segment().header.running.load(); ++i) std::this_thread::sleep_for(1ms);
    }
    ~Rig() { finish(); }
    void finish() {
        stop = true;
        if (thread.joinable()) thread.join();
    }
    std::uint64_t cycle() const { return seg.segment().header.cycle.load(); }
    bool wait_cycle(std::uint64_t c, std::chrono::milliseconds limit = 3000ms) const {
        const auto end = std::chrono::steady_clock::now() + limit;
        while (cycle() < c) {
            if (std::chrono::steady_clock::now() > end) return false;
            std::this_thread::yield();  // two cores, shared: leave the server its share
        }
        return true;
    }
};

SimServerOptions lockstep(double timeout_s = 5.0) {
    SimServerOptions so;
    so.clock = sim::ClockMode::lockstep;
    so.period_s = 1e-3;
    so.command_timeout_s = timeout_s;
    so.record = true;
    return so;
}

TEST(SimServer, ClientRejectsMissingSegmentAndBadIndex) {
    try {
        SimulatedJoint j("vdc-test-no-such-" + std::to_string(::getpid()), 0);
        FAIL();
    } catch (const std::runtime_error& e) {
        EXPECT_NE(std::string(e.what()).find("start vdc-sim-arm"), std::string::npos) << e.what();
    }
    Rig rig(simtest::random_robot(2, 1), lockstep(), Eigen::VectorXd::Zero(2));
    EXPECT_THROW(SimulatedJoint(rig.seg.name(), 2), std::runtime_error);
    // A second simulator on the same name while the first runs is refused.
    EXPECT_THROW(sim::SharedSegment::create(rig.seg.name(), 2, 1e-3, sim::ClockMode::lockstep), std::runtime_error);
}

// Lock-step: exactly one period per complete set of torques, never without it, and the same
// trajectory as an offline SimArm fed the same torques (bit for bit: same operations).
TEST(SimServer, LockstepAdvancesOnePeriodPerCompleteTorqueSet) {
    const auto robot = simtest::random_robot(2, 21);
    Eigen::VectorXd q0(2);
    q0 << 0.3, -0.2;
    Rig rig(robot, lockstep(), q0);
    SimulatedJoint j0(rig.seg.name(), 0), j1(rig.seg.name(), 1);
    // Each read must see the step the last torque set completes: a generous wait so a
    // preempted simulator thread (2 shared cores) cannot make a read give up.
    j0.set_lockstep_read_wait(2'000'000'000);
    j1.set_lockstep_read_wait(2'000'000'000);

    std::this_thread::sleep_for(30ms);
    EXPECT_EQ(rig.cycle(), 0u) << "no module enabled: the arm must not advance";
    ASSERT_TRUE(j0.enable());
    ASSERT_TRUE(j1.enable());
    j0.set_brake(false);
    j1.set_brake(false);

    SimArm offline(robot, SimArmOptions{1e-3, 2});
    offline.set_state(q0, Eigen::VectorXd::Zero(2));
    for (std::uint64_t c = 0; c < 20; ++c) {
        vdc::drv::JointReading r0, r1;
        ASSERT_TRUE(j0.read(r0));
        ASSERT_TRUE(j1.read(r1));
        EXPECT_EQ(r0.sample, c + 1);
        EXPECT_EQ(r0.position, offline.position(0));
        EXPECT_EQ(r1.velocity, offline.velocity(1));
        const double tau[2] = {0.5 * std::sin(0.1 * static_cast<double>(c)), -0.3};
        ASSERT_TRUE(j0.command_torque(tau[0]));
        if (c % 5 == 0) {
            std::this_thread::sleep_for(10ms);
            EXPECT_EQ(rig.cycle(), c) << "advanced with one torque missing";
        }
        ASSERT_TRUE(j1.command_torque(tau[1]));
        ASSERT_TRUE(rig.wait_cycle(c + 1));
        EXPECT_EQ(rig.cycle(), c + 1) << "more than one period for one torque set";
        EXPECT_NEAR(rig.seg.segment().header.sim_time.load(), 1e-3 * static_cast<double>(c + 1), 1e-15);
        offline.step_period(tau);
    }
    std::this_thread::sleep_for(10ms);
    EXPECT_EQ(rig.cycle(), 20u);
    sim::StateSample s;
    ASSERT_TRUE(sim::read_state(rig.seg.segment().slots[1], s));
    EXPECT_EQ(s.applied_torque, -0.3);
    rig.finish();
    EXPECT_EQ(rig.summary.cycles, 20u);
    EXPECT_EQ(rig.summary.missed_commands[0] + rig.summary.missed_commands[1], 0u);
    EXPECT_EQ(rig.server.rows().size(), 20u * 7u);  // t, q×2, q̇×2, τ×2 per cycle
}

// While the lock-step arm waits for torques it sleeps on the segment's command word (no
// polling); each command wakes it. A lost wake-up would leave each step to the sleep's slice
// (50 ms): 100 steps, each commanded while the arm sleeps, in well under a quarter of that
// per step rule that out.
TEST(SimServer, LockstepArmSleepsOnTheCommandWordAndACommandWakesIt) {
    const auto robot = simtest::random_robot(1, 5);
    Rig rig(robot, lockstep(), Eigen::VectorXd::Zero(1));
    SimulatedJoint j(rig.seg.name(), 0);
    j.set_lockstep_read_wait(2'000'000'000);
    ASSERT_TRUE(j.enable());
    auto& h = rig.seg.segment().header;
    bool asleep = false;
    for (int i = 0; i < 2000 && !asleep; ++i) {
        std::this_thread::sleep_for(1ms);
        asleep = h.command_waiters.load() == 1;
    }
    EXPECT_TRUE(asleep) << "the arm does not wait on the command word";
    EXPECT_EQ(rig.cycle(), 0u);
    const auto start = std::chrono::steady_clock::now();
    for (std::uint64_t c = 0; c < 100; ++c) {
        vdc::drv::JointReading r;
        ASSERT_TRUE(j.read(r));
        // Command only once the arm sleeps again (past its 50 us spin), so the wake is what moves it.
        while (h.command_waiters.load() == 0) std::this_thread::yield();
        ASSERT_TRUE(j.command_torque(0.01));
        ASSERT_TRUE(rig.wait_cycle(c + 1));
    }
    const double per_step_ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count() / 100;
    EXPECT_LT(per_step_ms, 1e-6 * static_cast<double>(sim::command_wait_slice_ns) / 4);
    rig.finish();
    EXPECT_EQ(rig.summary.cycles, 100u);
    EXPECT_EQ(rig.summary.missed_commands[0], 0u);
}

// A daemon answers the next request right after its torque: in lock-step read() waits for the
// step that torque completes instead of returning the same cycle again.
TEST(SimServer, LockstepReadAfterCommandSeesTheNextCycle) {
    const auto robot = simtest::random_robot(2, 22);
    Rig rig(robot, lockstep(), Eigen::VectorXd::Zero(2));
    SimulatedJoint j0(rig.seg.name(), 0), j1(rig.seg.name(), 1);
    // Semantics, not timing: a generous wait so a preempted simulator thread (2 shared
    // cores) cannot make the read give up.
    j0.set_lockstep_read_wait(2'000'000'000);
    j1.set_lockstep_read_wait(2'000'000'000);
    j0.enable();
    j1.enable();
    vdc::drv::JointReading r;
    for (std::uint64_t c = 0; c < 50; ++c) {
        ASSERT_TRUE(j0.read(r));
        ASSERT_EQ(r.sample, c + 1);
        ASSERT_TRUE(j1.read(r));
        ASSERT_EQ(r.sample, c + 1);
        j0.command_torque(0.1);
        j1.command_torque(0.2);
    }
    // The last torque set completes cycle 49; stopping before that step would race it.
    ASSERT_TRUE(rig.wait_cycle(50));
    rig.finish();
    EXPECT_EQ(rig.summary.cycles, 50u);
    EXPECT_EQ(rig.summary.missed_commands[0] + rig.summary.missed_commands[1], 0u);
}

// One module a step ahead of the other (it has answered the awaited cycle, the other not yet,
// as after a stall in which the arm stepped on its timeout): with the default read wait (a
// quarter period) its next read gives up on a step that only the other module's torque can
// bring and returns the current state; its torque for the same cycle then replaces the
// first, the arm steps with both, and the two are in step again. The old default (100 ms)
// blocked here, and in vdc-hil kept one daemon's replies late in every cycle.
TEST(SimServer, LockstepModuleAheadDoesNotWaitAndFallsBackInStep) {
    const auto robot = simtest::random_robot(2, 23);
    Rig rig(robot, lockstep(), Eigen::VectorXd::Zero(2));
    SimulatedJoint j0(rig.seg.name(), 0), j1(rig.seg.name(), 1);
    for (SimulatedJoint* j : {&j0, &j1}) {
        j->enable();
        j->set_brake(false);  // so that the applied torque shows which command was used
    }
    vdc::drv::JointReading r;
    ASSERT_TRUE(j0.read(r));
    ASSERT_EQ(r.sample, 1u);
    ASSERT_TRUE(j0.command_torque(0.5));  // j0 has answered cycle 0; j1 has not
    const auto t0 = std::chrono::steady_clock::now();
    ASSERT_TRUE(j0.read(r));
    // The wait is 0.25 ms at this 1 kHz segment; 50 ms allows a preempted test thread on two
    // shared cores and is still half the old default it must not come near.
    EXPECT_LT(std::chrono::steady_clock::now() - t0, 50ms) << "read waited for a step j1 must bring";
    EXPECT_EQ(r.sample, 1u);  // still cycle 0: the arm cannot have stepped
    EXPECT_EQ(rig.cycle(), 0u);
    ASSERT_TRUE(j0.command_torque(0.1));  // answers cycle 0 again: replaces 0.5
    // From here the reads must see each step: a generous wait, semantics not timing.
    j0.set_lockstep_read_wait(2'000'000'000);
    j1.set_lockstep_read_wait(2'000'000'000);
    ASSERT_TRUE(j1.read(r));
    ASSERT_EQ(r.sample, 1u);
    ASSERT_TRUE(j1.command_torque(0.2));  // now both are in: the arm steps
    ASSERT_TRUE(j0.read(r));              // waits for that step
    EXPECT_EQ(r.sample, 2u);
    sim::StateSample s0;
    ASSERT_TRUE(sim::read_state(rig.seg.segment().slots[0], s0));
    EXPECT_EQ(s0.applied_torque, 0.1) << "the arm must apply j0's latest torque for the cycle";
    ASSERT_TRUE(j1.read(r));
    EXPECT_EQ(r.sample, 2u);
    // In step from here: both answer cycle 1 and the arm steps once more.
    ASSERT_TRUE(j0.command_torque(0.0));
    ASSERT_TRUE(j1.command_torque(0.0));
    ASSERT_TRUE(rig.wait_cycle(2));
    rig.finish();
    EXPECT_EQ(rig.summary.cycles, 2u);
    EXPECT_EQ(rig.summary.missed_commands[0] + rig.summary.missed_commands[1], 0u);
}

// A client thread drives the arm with a PD law over shared memory while the test thread
// watches: the round trip works with two threads and the torques land in the truth log.
TEST(SimServer, RoundTripTwoThreads) {
    const auto robot = simtest::random_robot(3, 5);
    Rig rig(robot, lockstep(), Eigen::VectorXd::Constant(3, 0.2));
    std::atomic<int> failed_reads{0}, wrong_samples{0};
    std::thread client([&] {
        SimulatedJoint j[3] = {{rig.seg.name(), 0}, {rig.seg.name(), 1}, {rig.seg.name(), 2}};
        for (auto& x : j) {
            x.enable();
            x.set_brake(false);
        }
        for (std::uint64_t c = 0; c < 200; ++c) {
            const auto give_up = std::chrono::steady_clock::now() + 3s;  // never hang the test
            while (j[0].simulator_cycle() < c && std::chrono::steady_clock::now() < give_up)
                std::this_thread::yield();
            for (auto& x : j) {
                vdc::drv::JointReading r;
                if (!x.read(r)) {
                    ++failed_reads;
                    continue;
                }
                if (r.sample != c + 1) ++wrong_samples;
                x.command_torque(-20.0 * r.position - 2.0 * r.velocity);
            }
        }
        // Stay enabled until the last set is applied: the joints' destructors disable the
        // drives, and a disabled module's torque is never applied.
        const auto end = std::chrono::steady_clock::now() + 3s;
        while (j[0].simulator_cycle() < 200 && std::chrono::steady_clock::now() < end) std::this_thread::yield();
    });
    client.join();
    ASSERT_TRUE(rig.wait_cycle(200));
    EXPECT_EQ(failed_reads.load(), 0);
    EXPECT_EQ(wrong_samples.load(), 0) << "a read returned another cycle than the one awaited";
    rig.finish();
    EXPECT_EQ(rig.summary.cycles, 200u);
    const auto& rows = rig.server.rows();
    ASSERT_EQ(rows.size(), 200u * 10u);
    // Every logged torque is the PD law of the logged state of the same cycle.
    for (std::size_t c = 0; c < 200; ++c)
        for (int k = 0; k < 3; ++k) {
            const double q = rows[c * 10 + 1 + k], qd = rows[c * 10 + 4 + k], tau = rows[c * 10 + 7 + k];
            EXPECT_DOUBLE_EQ(tau, -20.0 * q - 2.0 * qd) << "cycle " << c << " joint " << k;
        }
}

// A module that stops answering: after the timeout the arm steps with zero torque for it,
// counted and flagged; a disabled module's torque is zero at once.
TEST(SimServer, MissingModuleTimesOutAndDisabledModuleGetsZero) {
    const auto robot = simtest::random_robot(2, 3);
    Rig rig(robot, lockstep(0.1), Eigen::VectorXd::Zero(2));
    SimulatedJoint j0(rig.seg.name(), 0), j1(rig.seg.name(), 1);
    j0.enable();
    j1.enable();
    j0.set_brake(false);
    j1.set_brake(false);
    vdc::drv::JointReading r;
    j0.read(r);
    j1.read(r);
    j0.command_torque(1.0);
    j1.command_torque(2.0);
    ASSERT_TRUE(rig.wait_cycle(1));
    // Cycle 1: only j0 answers. The server waits 100 ms, then steps with τ1 = 0.
    j0.read(r);
    j0.command_torque(1.0);
    ASSERT_TRUE(rig.wait_cycle(2, 2000ms));
    sim::StateSample s;
    ASSERT_TRUE(sim::read_state(rig.seg.segment().slots[1], s));
    EXPECT_EQ(s.applied_torque, 0.0);
    EXPECT_EQ(rig.seg.segment().slots[1].missed_commands.load(), 1u);
    EXPECT_TRUE(j1.faults() & vdc::drv::fault::missed_command);
    j1.disable();
    EXPECT_TRUE(j1.enable()) << "missed_command is a report: it does not block enabling";
    j1.clear_faults();
    EXPECT_EQ(j1.faults(), 0u);

    // j1 disabled: the arm no longer waits for it and applies zero; j0 alone drives it.
    j1.disable();
    EXPECT_FALSE(j1.command_torque(3.0)) << "a disabled drive refuses torque";
    for (std::uint64_t c = 2; c < 6; ++c) {
        j0.read(r);
        j0.command_torque(1.5);
        ASSERT_TRUE(rig.wait_cycle(c + 1, 1000ms));
    }
    ASSERT_TRUE(sim::read_state(rig.seg.segment().slots[0], s));
    EXPECT_EQ(s.applied_torque, 1.5);
    ASSERT_TRUE(sim::read_state(rig.seg.segment().slots[1], s));
    EXPECT_EQ(s.applied_torque, 0.0);
    rig.finish();
    EXPECT_EQ(rig.summary.missed_commands[1], 1u) << "disabled cycles are not missed cycles";
    // The final disable; the brief disable → enable around clear_faults() may or may not have
    // been polled by the server.
    EXPECT_GE(rig.summary.torque_off[1].events, 1u);
    EXPECT_LE(rig.summary.torque_off[1].events, 2u);
    EXPECT_GE(rig.summary.torque_off[1].max_disable_to_zero_s, 0.0);
    EXPECT_LT(rig.summary.torque_off[1].max_disable_to_zero_s, 1.0);
}

// Torque limits from the descriptor clip what the drive applies; an engaged brake applies
// zero and holds the joint.
TEST(SimServer, TorqueLimitAndBrake) {
    auto robot = simtest::random_robot(2, 4);
    robot.modules[0].limits.torque = 2.0;
    Rig rig(robot, lockstep(), Eigen::VectorXd::Constant(2, 0.4));
    SimulatedJoint j0(rig.seg.name(), 0), j1(rig.seg.name(), 1);
    j0.enable();
    j1.enable();
    j0.set_brake(false);  // j1 stays braked (the power-on state)
    vdc::drv::JointReading r;
    for (std::uint64_t c = 0; c < 50; ++c) {
        j0.read(r);
        j1.read(r);
        j0.command_torque(-7.0);
        j1.command_torque(5.0);
        ASSERT_TRUE(rig.wait_cycle(c + 1));
    }
    sim::StateSample s0, s1;
    ASSERT_TRUE(sim::read_state(rig.seg.segment().slots[0], s0));
    ASSERT_TRUE(sim::read_state(rig.seg.segment().slots[1], s1));
    EXPECT_EQ(s0.applied_torque, -2.0);
    EXPECT_EQ(s1.applied_torque, 0.0);
    EXPECT_EQ(s1.position, 0.4);  // held exactly (SimArmDynamics.BrakeHoldsTheJoint)
    EXPECT_EQ(rig.seg.segment().slots[0].saturated.load(), 50u);
}

// Real time: ticks on the wall clock, with or without torques; a stale command is zeroed.
TEST(SimServer, RealtimeRunsOnTheClockAndZeroesStaleCommands) {
    const auto robot = simtest::random_robot(1, 6);
    SimServerOptions so;
    so.clock = sim::ClockMode::realtime;
    so.period_s = 1e-3;
    so.command_timeout_s = 0.01;
    so.duration_s = 0.1;
    so.record = true;
    Rig rig(robot, so, Eigen::VectorXd::Zero(1));
    SimulatedJoint j(rig.seg.name(), 0);
    ASSERT_TRUE(j.enable());
    j.set_brake(false);
    j.command_torque(0.7);  // then silence: after 10 ms the arm treats it as missing
    rig.thread.join();
    EXPECT_EQ(rig.summary.cycles, 100u);
    EXPECT_GE(rig.summary.wall_time_s, 0.099) << "cannot finish before its schedule: 100 ticks of 1 ms";
    // The torque acts in one contiguous block of ticks that lie within 10 ms of the command:
    // ~10 on time, up to 10 more if a preempted simulator catches up late ticks at once (it
    // resynchronises beyond 10 periods). Then zero to the end, each of those ticks missed.
    const auto& rows = rig.server.rows();
    ASSERT_EQ(rows.size(), 100u * 4u);
    int first = -1, last = -1, applied = 0;
    for (int c = 0; c < 100; ++c)
        if (rows[static_cast<std::size_t>(c) * 4 + 3] == 0.7) {
            if (first < 0) first = c;
            last = c;
            ++applied;
        }
    ASSERT_GE(applied, 1);
    EXPECT_EQ(last - first + 1, applied) << "one contiguous block";
    EXPECT_LE(applied, 22);
    EXPECT_LT(last, 99) << "the stale command must have been dropped before the end";
    EXPECT_GE(rig.summary.missed_commands[0], static_cast<std::uint64_t>(99 - last));
    EXPECT_FALSE(rig.seg.segment().header.running.load());
    EXPECT_TRUE(j.faults() & vdc::drv::fault::communication) << "simulator stopped";
    EXPECT_FALSE(j.enable());
}

// A simulator that died without clearing `running` (SIGKILL) is recognised by its heartbeat.
TEST(SimServer, CrashedSimulatorIsSeenThroughItsHeartbeat) {
    auto seg = sim::SharedSegment::create(unique_name(), 1, 1e-3, sim::ClockMode::realtime);
    auto& h = seg.segment().header;
    SimulatedJoint j(seg.name(), 0);
    timespec ts{};
    clock_gettime(CLOCK_MONOTONIC, &ts);
    const std::int64_t now = static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
    h.running = 1;
    h.heartbeat_ns = now;
    EXPECT_EQ(j.faults(), 0u);
    EXPECT_TRUE(j.enable());
    h.heartbeat_ns = now - sim::heartbeat_stale_ns - 1;  // as if it stopped beating a second ago
    EXPECT_TRUE(j.faults() & vdc::drv::fault::communication);
    vdc::drv::JointReading r;
    EXPECT_FALSE(j.read(r));
    EXPECT_FALSE(j.command_torque(1.0));
}

// ---- The arm's one step word: waiter registration, no wake-up without a waiter ----

// announce_step advances the word and calls FUTEX_WAKE only for a registered waiter.
TEST(StepWord, AnnounceWakesOnlyRegisteredWaiters) {
    auto seg = sim::SharedSegment::create(unique_name(), 1, 1e-3, sim::ClockMode::lockstep);
    auto& h = seg.segment().header;
    EXPECT_FALSE(sim::announce_step(h)) << "nobody waits: no system call";
    EXPECT_EQ(h.step_seq.load(), 1u);
    EXPECT_EQ(h.step_wakes.load(), 0u);
    h.step_waiters.store(1);  // as wait_step does before it sleeps
    EXPECT_TRUE(sim::announce_step(h));
    EXPECT_EQ(h.step_seq.load(), 2u);
    EXPECT_EQ(h.step_wakes.load(), 1u);
    h.step_waiters.store(0);
    // A word that already moved on is not slept on; a timeout is reported as such.
    EXPECT_EQ(sim::wait_step(h, 1u, 1'000'000'000), sim::StepWait::changed);
    EXPECT_EQ(sim::wait_step(h, 2u, 1'000'000), sim::StepWait::timed_out);
    EXPECT_EQ(h.step_waiters.load(), 0u) << "a waiter deregisters after the wait";
}

// No lost wake-up: a waiter and a waker racing through thousands of steps, the waker
// announcing at once, after a short spin or after a sleep (waiter not yet registered, between
// its registration and the kernel, asleep in the kernel). A wake-up lost in any of these
// would leave the waiter asleep for its whole 2 s timeout.
TEST(StepWord, NoLostWakeUpBetweenRacingThreads) {
    auto seg = sim::SharedSegment::create(unique_name(), 1, 1e-3, sim::ClockMode::lockstep);
    auto& h = seg.segment().header;
    constexpr std::uint32_t rounds = 20000;
    std::atomic<std::uint32_t> done{0};  // rounds the waiter has completed
    std::atomic<bool> quit{false};       // a lost wake-up was seen: stop early, do not hang
    std::atomic<int> timed_out{0};
    int woken = 0, changed = 0;
    std::thread waiter([&] {
        for (std::uint32_t i = 0; i < rounds && !quit.load(); ++i) {
            while (h.step_seq.load(std::memory_order_acquire) == i && !quit.load()) {
                const auto r = sim::wait_step(h, i, 2'000'000'000);
                if (r == sim::StepWait::timed_out)
                    ++timed_out;
                else
                    ++(r == sim::StepWait::woken ? woken : changed);
            }
            done.store(i + 1, std::memory_order_release);
        }
    });
    std::mt19937 rng(11);
    // Mostly at once or after a spin of up to ~0.2 us (the waiter registers within that of
    // its acknowledgement), one round in ten after a sleep (the waiter is asleep by then).
    std::uniform_int_distribution<int> how(0, 19), spin(0, 400), sleep_us(20, 200);
    std::uint32_t stuck_round = rounds;
    for (std::uint32_t i = 0; i < rounds && stuck_round == rounds; ++i) {
        const int mode = how(rng);
        if (mode >= 18)
            std::this_thread::sleep_for(std::chrono::microseconds(sleep_us(rng)));
        else if (mode >= 9)
            for (int k = spin(rng); k > 0; --k) __asm__ __volatile__("" ::: "memory");  // kept
        sim::announce_step(h);
        while (done.load(std::memory_order_acquire) <= i) {
            if (timed_out.load() > 0) {
                stuck_round = i;
                break;
            }
            std::this_thread::yield();
        }
    }
    quit.store(true);
    sim::announce_step(h);  // releases a waiter still asleep
    waiter.join();
    EXPECT_EQ(timed_out.load(), 0) << "a wait ended by its 2 s timeout (round " << stuck_round
                                   << "): a lost wake-up";
    EXPECT_EQ(stuck_round, rounds);
    EXPECT_GT(woken, 0) << "the test never had the waiter asleep when the step came";
    // `changed` (announced between the waiter's check and its sleep) is a window of a few
    // nanoseconds: counted for the record, not required.
    RecordProperty("woken", woken);
    RecordProperty("changed", changed);
    EXPECT_EQ(h.step_waiters.load(), 0u);
}

// Lock-step with clients that never wait (each reads after the step is out): the arm steps
// every cycle without a single FUTEX_WAKE. (The per-slot scheme made one per slot and step.)
TEST(SimServer, LockstepPublishIssuesNoWakeWhenNobodyWaits) {
    constexpr int n = 12;
    const auto robot = simtest::random_robot(n, 31);
    Rig rig(robot, lockstep(), Eigen::VectorXd::Zero(n));
    std::vector<std::unique_ptr<SimulatedJoint>> j;
    for (int k = 0; k < n; ++k) {
        j.push_back(std::make_unique<SimulatedJoint>(rig.seg.name(), static_cast<unsigned>(k)));
        j.back()->enable();
    }
    const std::uint32_t seq0 = rig.seg.segment().header.step_seq.load();
    for (std::uint64_t c = 0; c < 100; ++c) {
        ASSERT_TRUE(rig.wait_cycle(c));  // the state of cycle c is out: no read needs to wait
        for (auto& x : j) {
            vdc::drv::JointReading r;
            ASSERT_TRUE(x->read(r));
            ASSERT_EQ(r.sample, c + 1);
            ASSERT_TRUE(x->command_torque(0.0));
        }
    }
    ASSERT_TRUE(rig.wait_cycle(100));
    const auto& h = rig.seg.segment().header;
    EXPECT_GE(h.step_seq.load() - seq0, 100u) << "one announcement per step";
    rig.finish();
    EXPECT_EQ(rig.summary.cycles, 100u);
    for (auto& x : j) EXPECT_EQ(x->lockstep_wait_stats().waits, 0u) << "a read waited: the test is void";
    EXPECT_EQ(rig.summary.step_wakes, 0u) << "publish woke the futex although nobody waited";
    EXPECT_EQ(h.step_wakes.load(), 0u);
    EXPECT_EQ(h.step_waiters.load(), 0u);
}

// Simulated CAN drives (vdc-drive-sim: LockstepTag::awaited_cycle): the modules' RPDOs at D
// reach the drives one after the other, each sets the torque of the step the arm awaits, and
// the arm steps after the last; the SYNCs come later and every drive samples that one step.
// A brake release's second RPDO right after the first replaces the torque for the same step.
// A SYNC before the step (one drive's RPDO is late) waits for it.
TEST(SimServer, LockstepDrivesStepOncePerMasterCycleAndSampleThatStep) {
    constexpr int n = 3;
    const auto robot = simtest::random_robot(n, 33);
    Rig rig(robot, lockstep(), Eigen::VectorXd::Zero(n));
    std::vector<std::unique_ptr<SimulatedJoint>> d;
    for (int k = 0; k < n; ++k) {
        d.push_back(std::make_unique<SimulatedJoint>(rig.seg.name(), static_cast<unsigned>(k)));
        d.back()->set_lockstep_tag(vdc::drv::LockstepTag::awaited_cycle);
        d.back()->set_lockstep_read_wait(2'000'000'000);  // semantics, not timing
        d.back()->enable();
    }
    constexpr std::uint64_t cycles = 200;
    for (std::uint64_t c = 0; c < cycles; ++c) {
        std::this_thread::sleep_for(300us);  // a drive's RPDOs of two cycles: more than a tenth of a period apart
        const bool late_one = c % 9 == 4;  // drive 2's RPDO comes after the others' SYNCs
        for (int k = 0; k < n; ++k) {
            if (late_one && k == 2) continue;
            ASSERT_TRUE(d[static_cast<std::size_t>(k)]->command_torque(0.01 * (k + 1)));
            if (c % 7 == 3 && k == 1) {
                ASSERT_TRUE(d[1]->command_torque(0.02));  // a brake release's pair
            }
        }
        std::thread late;
        if (late_one)
            late = std::thread([&] {
                std::this_thread::sleep_for(2ms);
                d[2]->command_torque(0.03);
            });
        for (int k = 0; k < n; ++k) {
            if (late_one && k == 2) continue;
            vdc::drv::JointReading r;
            ASSERT_TRUE(d[static_cast<std::size_t>(k)]->read(r));  // waits for the late RPDO's step
            ASSERT_EQ(r.sample, c + 2) << "drive " << k << " in master cycle " << c;
        }
        if (late.joinable()) late.join();
        if (late_one) {
            vdc::drv::JointReading r;
            ASSERT_TRUE(d[2]->read(r));
            ASSERT_EQ(r.sample, c + 2);
        }
        EXPECT_EQ(rig.seg.segment().header.cycle.load(), c + 1) << "the arm stepped more than once";
    }
    rig.finish();
    EXPECT_EQ(rig.summary.cycles, cycles);
    for (int k = 0; k < n; ++k) EXPECT_EQ(rig.summary.missed_commands[static_cast<std::size_t>(k)], 0u);
    EXPECT_GE(d[0]->lockstep_wait_stats().waits, cycles / 9) << "the SYNCs before a late RPDO's step did not wait";
    EXPECT_EQ(d[0]->lockstep_wait_stats().gave_up, 0u);
}

// A module blocked in its lock-step read (its torque is in, the other module's not yet) is
// woken by the step the other module's torque brings, cycle after cycle, with the other
// module answering after a random delay so the read is caught polling, registering and
// asleep. A lost wake-up would show as a futex wait that sleeps to its end: about a second
// (until the heartbeat it saw would be stale), far beyond any step here.
TEST(SimServer, LockstepReadBlockedOnTheStepIsWoken) {
    const auto robot = simtest::random_robot(2, 32);
    Rig rig(robot, lockstep(), Eigen::VectorXd::Zero(2));
    SimulatedJoint j0(rig.seg.name(), 0), j1(rig.seg.name(), 1);
    j0.set_lockstep_read_wait(2'000'000'000);  // semantics, not timing
    j1.set_lockstep_read_wait(2'000'000'000);
    j0.enable();
    j1.enable();
    constexpr std::uint64_t cycles = 300;
    std::atomic<int> wrong0{0}, wrong1{0};
    std::atomic<std::uint64_t> answered0{0};  // cycles j0 has answered
    std::thread t0([&] {
        vdc::drv::JointReading r;
        for (std::uint64_t c = 0; c < cycles; ++c) {
            if (!j0.read(r) || r.sample != c + 1) ++wrong0;  // after c > 0: waits for step c
            j0.command_torque(0.1);
            answered0.store(c + 1, std::memory_order_release);
        }
    });
    std::mt19937 rng(5);
    std::uniform_int_distribution<int> delay_us(0, 400);
    vdc::drv::JointReading r;
    for (std::uint64_t c = 0; c < cycles; ++c) {
        if (!j1.read(r) || r.sample != c + 1) ++wrong1;
        // j1 answers only after j0 has: j0's next read then waits for the step j1 brings.
        const auto give_up = std::chrono::steady_clock::now() + 3s;
        while (answered0.load(std::memory_order_acquire) <= c && std::chrono::steady_clock::now() < give_up)
            std::this_thread::yield();
        std::this_thread::sleep_for(std::chrono::microseconds(delay_us(rng)));
        j1.command_torque(0.2);
    }
    t0.join();
    ASSERT_TRUE(rig.wait_cycle(cycles));
    rig.finish();
    EXPECT_EQ(wrong0.load(), 0);
    EXPECT_EQ(wrong1.load(), 0);
    EXPECT_EQ(rig.summary.cycles, cycles);
    EXPECT_EQ(rig.summary.missed_commands[0] + rig.summary.missed_commands[1], 0u);
    const auto& st = j0.lockstep_wait_stats();
    EXPECT_GE(st.waits, cycles / 2) << "j0 should have waited for most steps";
    EXPECT_GT(st.blocked, 0u) << "never asleep on the step word: the test is void";
    EXPECT_EQ(st.timed_out, 0u) << "a futex wait ran out although the step came: a lost wake-up";
    EXPECT_EQ(st.gave_up, 0u);
    EXPECT_GT(rig.summary.step_wakes, 0u);
    EXPECT_LE(rig.summary.step_wakes, cycles + 2) << "at most one FUTEX_WAKE per publish";
}

// The module host: one thread serving 12 SimulatedJoint objects, one per slot. Its first
// read of a cycle waits for the step (on the one word); the other eleven normally find it
// done, and the arm makes at most one FUTEX_WAKE per step.
TEST(SimServer, OneThreadHostingTwelveJointsWaitsOnOneWord) {
    constexpr int n = 12;
    const auto robot = simtest::random_robot(n, 33);
    Rig rig(robot, lockstep(), Eigen::VectorXd::Zero(n));
    std::vector<std::unique_ptr<SimulatedJoint>> j;
    for (int k = 0; k < n; ++k) {
        j.push_back(std::make_unique<SimulatedJoint>(rig.seg.name(), static_cast<unsigned>(k)));
        j.back()->set_lockstep_read_wait(2'000'000'000);
        j.back()->enable();
    }
    constexpr std::uint64_t cycles = 100;
    int wrong = 0;
    for (std::uint64_t c = 0; c < cycles; ++c) {
        for (auto& x : j) {
            vdc::drv::JointReading r;
            if (!x->read(r) || r.sample != c + 1) ++wrong;
        }
        for (auto& x : j) x->command_torque(0.0);
    }
    ASSERT_TRUE(rig.wait_cycle(cycles));
    rig.finish();
    EXPECT_EQ(wrong, 0);
    EXPECT_EQ(rig.summary.cycles, cycles);
    // The others wait only when the first read saw its own slot written while the simulator
    // was still writing the rest (it announces the step after the last slot).
    std::uint64_t others = 0;
    for (int k = 1; k < n; ++k) others += j[static_cast<std::size_t>(k)]->lockstep_wait_stats().waits;
    EXPECT_LT(others, cycles) << "the other joints should mostly find the step done";
    EXPECT_LE(rig.summary.step_wakes, cycles + 2) << "at most one FUTEX_WAKE per publish for the whole arm";
    EXPECT_EQ(j[0]->lockstep_wait_stats().timed_out, 0u);
}

// One thread serving several joints gives up on a step once: when the arm does not step (a
// slot's torque is missing), the first read waits its read wait and returns the old sample,
// the other joints' reads of that thread return the same sample at once instead of waiting in
// turn (three reads would otherwise hold the thread for three waits).
TEST(SimServer, AThreadThatGaveUpOnAStepDoesNotWaitForItAgain) {
    constexpr int n = 4;
    const auto robot = simtest::random_robot(n, 35);
    Rig rig(robot, lockstep(), Eigen::VectorXd::Zero(n));
    std::vector<std::unique_ptr<SimulatedJoint>> j;
    for (int k = 0; k < n; ++k) {
        j.push_back(std::make_unique<SimulatedJoint>(rig.seg.name(), static_cast<unsigned>(k)));
        j.back()->set_lockstep_read_wait(20'000'000);  // 20 ms
        j.back()->enable();
    }
    vdc::drv::JointReading r;
    for (auto& x : j) ASSERT_TRUE(x->read(r));
    for (int k = 0; k < n - 1; ++k) ASSERT_TRUE(j[static_cast<std::size_t>(k)]->command_torque(0.0));
    // Joint n-1 sends nothing: the arm waits for it (timeout 5 s) and does not step.
    for (int k = 0; k < n - 1; ++k) {
        ASSERT_TRUE(j[static_cast<std::size_t>(k)]->read(r));
        EXPECT_EQ(r.sample, 1u) << "joint " << k << ": the arm did not step, the sample is the first";
    }
    EXPECT_EQ(j[0]->lockstep_wait_stats().waits, 1u);
    EXPECT_EQ(j[0]->lockstep_wait_stats().gave_up, 1u);
    for (int k = 1; k < n - 1; ++k) {
        EXPECT_EQ(j[static_cast<std::size_t>(k)]->lockstep_wait_stats().waits, 0u) << "joint " << k;
        EXPECT_EQ(j[static_cast<std::size_t>(k)]->lockstep_wait_stats().skipped, 1u) << "joint " << k;
    }
    // The last torque comes, the arm steps, every read has the new sample and skips nothing.
    ASSERT_TRUE(j[n - 1]->command_torque(0.0));
    ASSERT_TRUE(rig.wait_cycle(1));
    for (int k = 0; k < n; ++k) {
        ASSERT_TRUE(j[static_cast<std::size_t>(k)]->read(r));
        EXPECT_EQ(r.sample, 2u) << "joint " << k;
    }
    for (int k = 1; k < n - 1; ++k) EXPECT_EQ(j[static_cast<std::size_t>(k)]->lockstep_wait_stats().skipped, 1u);
    rig.finish();
}

// A read blocked on the step returns as soon as the simulator stops (it announces the stop),
// not when its sleep (about a second, see LockstepReadBlockedOnTheStepIsWoken) runs out.
TEST(SimServer, StopWakesABlockedRead) {
    const auto robot = simtest::random_robot(2, 34);
    Rig rig(robot, lockstep(), Eigen::VectorXd::Zero(2));
    SimulatedJoint j0(rig.seg.name(), 0), j1(rig.seg.name(), 1);
    j0.enable();
    j1.enable();
    j0.set_lockstep_read_wait(5'000'000'000);
    vdc::drv::JointReading r;
    ASSERT_TRUE(j0.read(r));
    ASSERT_TRUE(j0.command_torque(0.1));  // j1 never answers: the arm does not step
    std::thread stopper([&] {
        const auto& h = rig.seg.segment().header;
        const auto give_up = std::chrono::steady_clock::now() + 3s;
        while (h.step_waiters.load() == 0 && std::chrono::steady_clock::now() < give_up) std::this_thread::yield();
        std::this_thread::sleep_for(10ms);  // the read is asleep on the step word
        rig.finish();
    });
    const auto t0 = std::chrono::steady_clock::now();
    j0.read(r);
    const auto waited = std::chrono::steady_clock::now() - t0;
    stopper.join();
    EXPECT_LT(waited, 2s);
    EXPECT_GE(j0.lockstep_wait_stats().blocked, 1u);
    EXPECT_EQ(j0.lockstep_wait_stats().timed_out, 0u) << "the stop did not wake the read";
    EXPECT_EQ(rig.summary.cycles, 0u);
}

// A daemon and an arm of different segment versions refuse each other, naming both versions.
TEST(SharedSegment, VersionMismatchIsRefusedWithBothVersions) {
    {
        auto seg = sim::SharedSegment::create(unique_name(), 1, 1e-3, sim::ClockMode::lockstep);
        seg.segment().header.version = sim::segment_version + 1;  // as a newer arm would write
        try {
            SimulatedJoint j(seg.name(), 0);
            FAIL() << "opened a segment of another version";
        } catch (const std::runtime_error& e) {
            const std::string m = e.what();
            EXPECT_NE(m.find("version " + std::to_string(sim::segment_version + 1)), std::string::npos) << m;
            EXPECT_NE(m.find("speaks version " + std::to_string(sim::segment_version)), std::string::npos) << m;
        }
    }
    // A version-1 arm's segment (one header line, then the slots): another size as well.
    const std::string name = "/" + unique_name();
    const int fd = ::shm_open(name.c_str(), O_CREAT | O_EXCL | O_RDWR, 0600);
    ASSERT_GE(fd, 0);
    const std::size_t v1_bytes = 64 + sim::max_modules * sizeof(sim::ModuleSlot);
    ASSERT_EQ(::ftruncate(fd, static_cast<off_t>(v1_bytes)), 0);
    void* p = ::mmap(nullptr, v1_bytes, PROT_READ | PROT_WRITE, MAP_SHARED, fd, 0);
    ::close(fd);
    ASSERT_NE(p, MAP_FAILED);
    const std::uint64_t magic = sim::segment_magic;
    const std::uint32_t v1 = 1;
    std::memcpy(static_cast<char*>(p) + 8, &v1, sizeof v1);
    std::memcpy(p, &magic, sizeof magic);
    ::munmap(p, v1_bytes);
    try {
        sim::SharedSegment::open(name);
        ADD_FAILURE() << "opened a version-1 segment";
    } catch (const std::runtime_error& e) {
        EXPECT_NE(std::string(e.what()).find("of version 1, this program speaks version"), std::string::npos)
            << e.what();
    }
    ::shm_unlink(name.c_str());
}

}  // namespace

// The drive's own watchdog, real time: an armed slot whose client falls silent keeps its last
// torque until the watchdog, then gets zero and its brake, latched until the client disables.
TEST(SimServer, TheDrivesWatchdogTakesTheTorqueOffWhenTheClientFallsSilent) {
    const auto robot = simtest::random_robot(1, 6);
    SimServerOptions so;
    so.clock = sim::ClockMode::realtime;
    so.period_s = 1e-3;
    so.command_timeout_s = 5.0;  // not what stops the torque here
    so.duration_s = 0.2;
    so.record = true;
    Rig rig(robot, so, Eigen::VectorXd::Zero(1));
    SimulatedJoint j(rig.seg.name(), 0);
    j.set_command_watchdog(20'000'000);  // 20 ms
    ASSERT_TRUE(j.enable());
    j.set_brake(false);
    j.command_torque(0.7);  // then silence (a killed daemon)
    const auto& slot = rig.seg.segment().slots[0];
    for (int i = 0; i < 2000 && slot.watchdog_trips.load() == 0; ++i) std::this_thread::sleep_for(1ms);
    ASSERT_EQ(slot.watchdog_trips.load(), 1u);
    EXPECT_NE(j.faults() & vdc::drv::fault::command_watchdog, 0u);
    EXPECT_FALSE(j.enable()) << "latched: refused until acknowledged";
    j.clear_faults();
    EXPECT_FALSE(j.enable()) << "the trip persists while the slot stays enabled";
    rig.thread.join();
    // The torque acted in one block from the command, for no longer than the watchdog (+ a
    // late tick's catch-up: the schedule resynchronises only beyond 10 periods), then zero.
    const auto& rows = rig.server.rows();
    int applied = 0, last = -1;
    for (std::size_t c = 0; c < rows.size() / 4; ++c)
        if (rows[c * 4 + 3] == 0.7) {
            ++applied;
            last = static_cast<int>(c);
        }
    EXPECT_GE(applied, 1);
    EXPECT_LE(applied, 20 + 10);
    EXPECT_LT(last, 190);
    const auto& off = rig.summary.torque_off[0];
    EXPECT_EQ(off.watchdog_trips, 1u);
    EXPECT_GE(off.max_last_command_to_trip_s, 0.020);
    EXPECT_LT(off.max_last_command_to_trip_s, 0.020 + 0.015);
    EXPECT_EQ(rig.summary.missed_commands[0], 0u) << "a trip is not a run of missed commands";
}

// Lock-step: a tripped slot is no longer waited for, so the rest of the arm goes on; a
// disable acknowledges the trip and the slot can be enabled again.
TEST(SimServer, LockstepStopsWaitingForASlotWhoseDriveWatchdogTripped) {
    const auto robot = simtest::random_robot(2, 4);
    Rig rig(robot, lockstep(5.0), Eigen::VectorXd::Zero(2));
    SimulatedJoint j0(rig.seg.name(), 0), j1(rig.seg.name(), 1);
    j0.set_lockstep_read_wait(2'000'000'000);
    j1.set_command_watchdog(30'000'000);  // 30 ms
    ASSERT_TRUE(j0.enable());
    ASSERT_TRUE(j1.enable());
    j0.set_brake(false);
    j1.set_brake(false);
    vdc::drv::JointReading r;
    ASSERT_TRUE(j1.read(r));
    j1.command_torque(0.3);  // j1 answers cycle 0, then falls silent
    const auto start = std::chrono::steady_clock::now();
    for (int c = 0; c < 50; ++c) {
        ASSERT_TRUE(j0.read(r));
        j0.command_torque(0.1);
    }
    ASSERT_TRUE(rig.wait_cycle(50));
    const double waited = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    EXPECT_LT(waited, 2.0) << "without the watchdog every cycle would wait the 5 s command timeout";
    EXPECT_EQ(rig.seg.segment().slots[1].watchdog_trips.load(), 1u);
    EXPECT_NE(j1.faults() & vdc::drv::fault::command_watchdog, 0u);
    sim::StateSample s1;
    ASSERT_TRUE(sim::read_state(rig.seg.segment().slots[1], s1));
    EXPECT_EQ(s1.applied_torque, 0.0);
    j1.disable();
    for (int i = 0; i < 1000 && j1.faults() != 0; ++i) {  // the next step sees the disable
        j0.read(r);
        j0.command_torque(0.1);
        j1.clear_faults();
    }
    EXPECT_TRUE(j1.enable()) << "acknowledged by the disable";
}
