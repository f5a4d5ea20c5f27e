// The master end to end over the in-process LoopbackBus: start-up, the control cycle, hold
// logic, the D values, and the allocation-free real-time loop.
#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <iterator>
#include <thread>
#include <unistd.h>

#include "test_arm.hpp"
#include "vdcbus/master/master_run.hpp"
#include "vdcbus/rt/allocation_guard.hpp"

using namespace vdc;
using namespace vdc::master;

namespace {
RobotDescription demo(std::size_t n = 6) {
    RobotDescription r = load_robot_file(std::string(VDCBUS_SOURCE_DIR) + "/robots/demo6.yaml");
    return n == 6 ? r : replicate_module(r, n);
}

MasterOptions options(const RobotDescription& r, double rate, Controller c, proto::Profile p) {
    MasterOptions o;
    o.robot = r;
    o.rate_hz = rate;
    o.controller = c;
    o.profile = p;
    o.priority = 0;  // tests run as ordinary threads
    o.cpu = -1;
    o.lock_memory = false;
    o.console_statistics = false;
    o.verbose = false;
    o.discovery_window_s = 0.05;
    // The shared 2-core test machine can delay a module thread by several periods; the hold
    // budget is not what these tests measure (HoldLogic below does).
    o.hold_cycles = 1'000'000;
    return o;
}
}  // namespace

TEST(MasterCycle, VdcTracksStandardAndSendsProjectionTorques) {
    const RobotDescription r = demo();
    const double rate = 200.0;
    test::TestArm arm(r, 1.0 / rate, false);
    for (std::size_t k = 0; k < 6; ++k) arm.plant.set_initial(k, 0.05 * static_cast<double>(k));
    Master m(options(r, rate, Controller::vdc, proto::Profile::full32), arm.bus.master(), arm.group());
    m.start_up();
    ASSERT_EQ(m.modules().size(), 6u);
    EXPECT_EQ(m.modules()[0].name, "m1");
    EXPECT_EQ(m.modules()[5].address, 6);
    m.enable();
    const CycleOutcome out = m.run(static_cast<std::uint64_t>(3 * rate));
    ASSERT_EQ(out.stop, StopKind::none);
    MasterRuntime& rt = m.runtime();

    // The last cycle's D: every module got exactly projection_torques of the C values the
    // master decoded, with this cycle's joint transforms (full32: float32 rounding of a
    // ≲ 10 N·m value, ≤ 1e-6 relative → 1e-5 N·m).
    std::array<CommD, kMaxModules> expect{};
    ChainData data = rt.chain_data;
    projection_torques(rt.chain, data, std::span<const CommC>(rt.c.data(), 6), std::span<CommD>(expect.data(), 6));
    for (std::size_t k = 0; k < 6; ++k) {
        for (int i = 0; i < 200 && arm.modules[k]->last_d_cycle() != rt.cycle; ++i)
            std::this_thread::sleep_for(std::chrono::milliseconds(5));
        ASSERT_EQ(arm.modules[k]->last_d_cycle(), rt.cycle) << "module " << k;
        EXPECT_NEAR(arm.modules[k]->last_d(), expect[k].projection_torque, 1e-5) << "module " << k;
    }
    EXPECT_EQ(m.finish(out), 0);
    const RunSummary& s = m.summary();
    EXPECT_EQ(s.cycles, static_cast<std::uint64_t>(3 * rate));
    // Exact model, standard trajectory (0.2 rad excursion): VDC tracks within 10 % of the
    // motion; a broken Step 2/6 would leave errors of the order of the excursion.
    std::fprintf(stderr, "vdc: tracking rms %.4g max %.4g\n", s.tracking_rms, s.tracking_max);
    EXPECT_LT(s.tracking_max, 0.02);
    EXPECT_FALSE(s.stopped_reason.has_value());
    for (auto& mod : arm.modules) EXPECT_EQ(mod->state.load(), static_cast<int>(proto::ModuleState::configured));
}

TEST(MasterCycle, HoldLogicStopsTheArmAndNamesTheModule) {
    const RobotDescription r = demo(3);
    const double rate = 200.0;
    test::TestArm arm(r, 1.0 / rate, false);
    MasterOptions o = options(r, rate, Controller::vdc, proto::Profile::compact16);
    o.hold_cycles = 3;
    o.robot.reset();  // no robot file: natural-sort order, default gravity
    o.expected_modules = 3;
    o.json = "/tmp/vdc_master_test_" + std::to_string(::getpid()) + ".json";
    o.log_csv = "/tmp/vdc_master_test_" + std::to_string(::getpid()) + ".csv";
    Master m(o, arm.bus.master(), arm.group());
    m.start_up();
    m.enable();
    CycleOutcome out = m.run(20);
    ASSERT_EQ(out.stop, StopKind::none) << m.describe(out);
    arm.modules[1]->silent = true;
    out = m.run(100);
    ASSERT_EQ(out.stop, StopKind::lost_a);
    EXPECT_EQ(out.module, 1);
    EXPECT_EQ(out.count, 4u);  // held for 3 cycles, lost on the 4th
    EXPECT_EQ(m.describe(out), "module m2 (address 2) lost: no A reply for 4 cycles");
    EXPECT_EQ(m.finish(out), 1);
    EXPECT_EQ(*m.summary().lost_module, "m2");
    EXPECT_EQ(arm.modules[0]->state.load(), static_cast<int>(proto::ModuleState::stopped));
    EXPECT_EQ(arm.modules[2]->state.load(), static_cast<int>(proto::ModuleState::stopped));
    EXPECT_GE(m.summary().lost_per_module[1], 4u);

    // The JSON summary has the contract's fields and the reason; the CSV one row per cycle.
    std::ifstream jf(o.json);
    const std::string json((std::istreambuf_iterator<char>(jf)), std::istreambuf_iterator<char>());
    for (const char* key : {"\"modules\": 3", "\"rate_hz\"", "\"duration_s\"", "\"cycles\"", "\"missed_deadlines\"",
                            "\"comm_us\": {\"p50\"", "\"p999\"", "\"wakeup_latency_us\"", "\"lost_replies\": {\"total\"",
                            "\"per_module\": {\"m1\": ", "\"tracking_rms_rad\"", "\"tracking_max_rad\"",
                            "\"tracking_rms_first_half_rad\"", "\"tracking_rms_second_half_rad\"", "\"controller\": \"vdc\"",
                            "\"profile\": \"compact16\"",
                            "\"stopped_reason\": \"module m2 (address 2) lost: no A reply for 4 cycles\"",
                            "\"lost_module\": \"m2\""})
        EXPECT_NE(json.find(key), std::string::npos) << key << " not in\n" << json;
    std::ifstream cf(o.log_csv);
    std::string header, line;
    std::getline(cf, header);
    EXPECT_EQ(header, "cycle,t_s,q_1,q_2,q_3,qd_1,qd_2,qd_3,tau_1,tau_2,tau_3,comm_us,phase_a_us,phase_bc_us,"
                      "wakeup_latency_us,missed,lost_replies");
    std::size_t rows = 0;
    while (std::getline(cf, line)) ++rows;
    EXPECT_EQ(rows, m.summary().cycles);
    std::remove(o.json.c_str());
    std::remove(o.log_csv.c_str());
}

TEST(MasterCycle, DescriptorDifferingFromRobotFileIsRefused) {
    RobotDescription r = demo(3);
    test::TestArm arm(r, 1e-3, false);
    r.modules[1].proximal_link.mass += 0.1;
    Master m(options(r, 200.0, Controller::vdc, proto::Profile::compact16), arm.bus.master(), arm.group());
    try {
        m.start_up();
        FAIL() << "start-up accepted a different descriptor";
    } catch (const MasterError& e) {
        EXPECT_EQ(e.exit_code(), 1);
        const std::string w = e.what();
        EXPECT_NE(w.find("module m2"), std::string::npos) << w;
        EXPECT_NE(w.find("proximal_link.mass"), std::string::npos) << w;
    }
}

TEST(MasterCycle, BaselinesTrackOnTheSameArm) {
    const RobotDescription r = demo();
    const double rate = 200.0;
    for (Controller c : {Controller::ctc, Controller::pid}) {
        test::TestArm arm(r, 1.0 / rate, true);
        Master m(options(r, rate, c, proto::Profile::full32), arm.bus.master(), arm.group());
        m.start_up();
        m.enable();
        const CycleOutcome out = m.run(static_cast<std::uint64_t>(3 * rate));
        ASSERT_EQ(out.stop, StopKind::none);
        EXPECT_EQ(m.finish(out), 0);
        // Stable and following: bounded well below the 0.2 rad excursion.
        EXPECT_LT(m.summary().tracking_max, c == Controller::ctc ? 0.02 : 0.05) << to_string(c);
        std::fprintf(stderr, "%s: tracking rms %.4g max %.4g\n", to_string(c), m.summary().tracking_rms,
                     m.summary().tracking_max);
    }
}

class AllocationFree : public ::testing::TestWithParam<std::tuple<Controller, proto::Profile>> {};

TEST_P(AllocationFree, ThousandCyclesAfterStartUpAllocateNothing) {
    const auto [controller, profile] = GetParam();
    const RobotDescription r = demo(3);
    const double rate = 1000.0;
    test::TestArm arm(r, 1.0 / rate, controller != Controller::vdc);
    Master m(options(r, rate, controller, profile), arm.bus.master(), arm.group());
    m.start_up();
    m.enable();
    m.run(5);  // first cycle sets the trajectory start
    {  // the counter is live in this binary: the assertion below can fail
        rt::AllocationGuard probe;
        auto p = std::make_unique<int>(1);
        ASSERT_EQ(probe.allocations(), 1u);
    }
    rt::AllocationGuard guard;
    const CycleOutcome out = m.run(1000);
    const auto allocations = guard.allocations();
    EXPECT_EQ(allocations, 0u);
    EXPECT_EQ(out.stop, StopKind::none);
    m.finish(out);
    EXPECT_EQ(m.summary().cycles, 1005u);
}

INSTANTIATE_TEST_SUITE_P(Controllers, AllocationFree,
                         ::testing::Values(std::make_tuple(Controller::vdc, proto::Profile::compact16),
                                           std::make_tuple(Controller::vdc, proto::Profile::full32),
                                           std::make_tuple(Controller::ctc, proto::Profile::full32),
                                           std::make_tuple(Controller::pid, proto::Profile::compact16)));

TEST(MasterCycle, InterruptStopsTheArm) {
    const RobotDescription r = demo(2);
    test::TestArm arm(r, 1.0 / 200.0, false);
    std::atomic<int> interrupt{0};
    MasterOptions o = options(r, 200.0, Controller::vdc, proto::Profile::compact16);
    o.interrupt = &interrupt;
    Master m(o, arm.bus.master(), arm.group());
    m.start_up();
    m.enable();
    ASSERT_EQ(m.run(10).stop, StopKind::none);
    interrupt = 15;  // what the SIGTERM handler of main() does
    const CycleOutcome out = m.run(10);
    ASSERT_EQ(out.stop, StopKind::interrupted);
    EXPECT_EQ(m.finish(out), 1);
    EXPECT_EQ(*m.summary().stopped_reason, "interrupted by signal 15");
    EXPECT_FALSE(m.summary().lost_module.has_value());
    for (auto& mod : arm.modules) EXPECT_EQ(mod->state.load(), static_cast<int>(proto::ModuleState::stopped));
}
