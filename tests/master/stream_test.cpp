// --trajectory stream:SOCKET, the pure parts (docs/streaming.md): the wire format, the limit
// checks, the rate limit (newest of a period wins), the follower's extrapolation, step checks
// and its stop-and-hold on a timeout; and one round trip of the socket thread with the client
// library over a real Unix-domain socket.
#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <thread>
#include <vector>

#include "vdcbus/master/stream_check.hpp"
#include "vdcbus/master/stream_feed.hpp"
#include "vdcbus/master/stream_follower.hpp"
#include "vdcbus/master/stream_protocol.hpp"
#include "vdcbus/master/stream_server.hpp"
#include "vdcbus/master/trajectory.hpp"
#include "vdcbus/rt/spsc_ring.hpp"
#include "vdcbus/stream/stream_client.hpp"

using namespace vdc::master;
using vdc::JointSetpoint;

namespace {

StreamSetpoint setpoint(std::uint64_t seq, double t, std::vector<JointSetpoint> j) {
    StreamSetpoint sp;
    sp.seq = seq;
    sp.t_s = t;
    sp.n = static_cast<std::uint32_t>(j.size());
    for (std::size_t k = 0; k < j.size(); ++k) sp.joint[k] = j[k];
    return sp;
}

std::vector<StreamJointLimits> demo_limits(std::size_t n) {  // robots/demo6.yaml's, q̈ the default
    return std::vector<StreamJointLimits>(n, StreamJointLimits{-2.9, 2.9, 2.0, 20.0});
}

}  // namespace

// ---- Wire format ----

TEST(StreamProtocol, HelloNamesTheVersion) {
    EXPECT_EQ(parse_hello("VDCSTREAM 1").version, 1);
    EXPECT_EQ(parse_hello("VDCSTREAM 1\r").version, 1);  // a CRLF client
    const HelloResult v2 = parse_hello("VDCSTREAM 2");
    EXPECT_EQ(v2.version, 0);
    EXPECT_NE(v2.error.find("version 2 is not supported"), std::string::npos) << v2.error;
    EXPECT_EQ(parse_hello("HELLO").version, 0);
    EXPECT_EQ(parse_hello("VDCSTREAM one").version, 0);
}

TEST(StreamProtocol, SetpointRoundTripsExactly) {
    // Values without a short decimal form: the shortest-round-trip text must read back bit for bit.
    const StreamSetpoint sp = setpoint(42, 0.1 + 0.2, {{1.0 / 3.0, -2.0 / 7.0, 1e-17}, {-2.9, 0.0, 19.999999999}});
    const std::string line = format_setpoint(sp);
    ASSERT_EQ(line.back(), '\n');
    const ParsedLine p = parse_line(std::string_view(line).substr(0, line.size() - 1), 2);
    ASSERT_EQ(p.kind, LineKind::setpoint) << p.error;
    EXPECT_EQ(p.setpoint.seq, 42u);
    EXPECT_EQ(p.setpoint.t_s, sp.t_s);
    ASSERT_EQ(p.setpoint.n, 2u);
    for (std::size_t k = 0; k < 2; ++k) {
        EXPECT_EQ(p.setpoint.joint[k].position, sp.joint[k].position);
        EXPECT_EQ(p.setpoint.joint[k].velocity, sp.joint[k].velocity);
        EXPECT_EQ(p.setpoint.joint[k].acceleration, sp.joint[k].acceleration);
    }
}

TEST(StreamProtocol, BadLinesSayWhatIsWrong) {
    EXPECT_EQ(parse_line("BYE", 3).kind, LineKind::bye);
    const ParsedLine few = parse_line("SP 7 0.5 0 0 0", 2);
    EXPECT_EQ(few.kind, LineKind::error);
    EXPECT_TRUE(few.has_seq);
    EXPECT_EQ(few.setpoint.seq, 7u);
    EXPECT_NE(few.error.find("expected 6"), std::string::npos) << few.error;
    const ParsedLine nan = parse_line("SP 8 0.5 0 nan 0", 1);
    EXPECT_EQ(nan.kind, LineKind::error);
    EXPECT_NE(nan.error.find("joint 1 qd 'nan'"), std::string::npos) << nan.error;
    const ParsedLine inf = parse_line("SP 9 inf 0 0 0", 1);
    EXPECT_NE(inf.error.find("<t>"), std::string::npos) << inf.error;
    const ParsedLine noseq = parse_line("SP x 0 0 0 0", 1);
    EXPECT_FALSE(noseq.has_seq);
    EXPECT_EQ(parse_line("MOVE 1 2", 1).kind, LineKind::error);
    EXPECT_EQ(parse_line("SP 1 0 0 0 0x", 1).kind, LineKind::error);
}

TEST(StreamProtocol, ClientReadsTheMastersLines) {
    StreamOptions o;
    const ServerLine h = parse_server_line(format_hello_reply(6, 1000.0, o));
    ASSERT_EQ(h.kind, ServerLine::hello);
    EXPECT_EQ(h.numbers, (std::vector<double>{6, 1000, o.timeout_s, o.max_step, o.max_velocity_step, o.max_acceleration}));
    const ServerLine l = parse_server_line(format_limit(2, {-2.9, 2.5, 2.0, 20.0}));
    ASSERT_EQ(l.kind, ServerLine::limit);
    EXPECT_EQ(l.numbers, (std::vector<double>{2, -2.9, 2.5, 2.0, 20.0}));
    StreamNotice n;
    n.kind = StreamNoticeKind::reject;
    n.seq = 12;
    n.reason = "position: joint 1 q 3 rad outside [-2.9, 2.9] rad";
    const ServerLine r = parse_server_line(format_notice(n));
    ASSERT_EQ(r.kind, ServerLine::reject);
    EXPECT_EQ(r.seq, 12u);
    EXPECT_EQ(r.text, n.reason.view());
    n.kind = StreamNoticeKind::state;
    n.mode = StreamMode::holding;
    n.t_s = 1.5;
    n.n = 2;
    n.q[0] = 0.25;
    n.q[1] = -0.5;
    const ServerLine s = parse_server_line(format_notice(n));
    ASSERT_EQ(s.kind, ServerLine::state);
    EXPECT_EQ(s.text, "holding");
    EXPECT_EQ(s.numbers, (std::vector<double>{1.5, 0.25, -0.5}));
}

// ---- Limits ----

TEST(StreamCheck, EachLimitIsNamed) {
    const auto lim = demo_limits(2);
    EXPECT_FALSE(check_limits(setpoint(1, 0, {{2.9, 2.0, -20.0}, {-2.9, -2.0, 20.0}}), lim)) << "the limits themselves pass";
    const auto pos = check_limits(setpoint(1, 0, {{0, 0, 0}, {2.95, 0, 0}}), lim);
    ASSERT_TRUE(pos);
    EXPECT_EQ(pos->rfind("position: joint 2", 0), 0u) << *pos;
    const auto vel = check_limits(setpoint(1, 0, {{0, -2.01, 0}, {0, 0, 0}}), lim);
    ASSERT_TRUE(vel);
    EXPECT_EQ(vel->rfind("velocity: joint 1", 0), 0u) << *vel;
    const auto acc = check_limits(setpoint(1, 0, {{0, 0, 0}, {0, 0, 20.5}}), lim);
    ASSERT_TRUE(acc);
    EXPECT_EQ(acc->rfind("acceleration: joint 2", 0), 0u) << *acc;
    EXPECT_TRUE(check_limits(setpoint(1, 0, {{0, 0, 0}}), lim)) << "one joint for two";
}

TEST(StreamCheck, ValidatorWantsIncreasingStamps) {
    StreamValidator v(demo_limits(1));
    EXPECT_FALSE(v.check(setpoint(1, 0.10, {{0, 0, 0}})));
    const auto same = v.check(setpoint(2, 0.10, {{0, 0, 0}}));
    ASSERT_TRUE(same);
    EXPECT_EQ(same->rfind("stale", 0), 0u) << *same;
    EXPECT_TRUE(v.check(setpoint(3, 0.11, {{3.0, 0, 0}}))) << "past the limit";
    EXPECT_FALSE(v.check(setpoint(4, 0.105, {{0, 0, 0}}))) << "a refused one does not move the stamp";
}

// ---- Rate limit ----

TEST(StreamRateLimit, TheNewestOfAPeriodWinsTheOthersAreSkipped) {
    vdc::rt::SpscRing<StreamSetpoint> ring(8);
    std::array<StreamSetpoint, 2> buf{};
    std::vector<std::uint64_t> skipped;
    auto pop = [&](StreamSetpoint& sp) { return ring.pop(sp); };
    auto skip = [&](const StreamSetpoint& sp) { skipped.push_back(sp.seq); };
    EXPECT_EQ(pop_newest(buf, pop, skip), -1);
    for (std::uint64_t s = 1; s <= 5; ++s) ring.push(setpoint(s, 0.001 * static_cast<double>(s), {{0, 0, 0}}));
    const int i = pop_newest(buf, pop, skip);
    ASSERT_GE(i, 0);
    EXPECT_EQ(buf[static_cast<std::size_t>(i)].seq, 5u);
    EXPECT_EQ(skipped, (std::vector<std::uint64_t>{1, 2, 3, 4}));
    skipped.clear();
    ring.push(setpoint(6, 0.006, {{0, 0, 0}}));
    const int j = pop_newest(buf, pop, skip);
    ASSERT_GE(j, 0);
    EXPECT_EQ(buf[static_cast<std::size_t>(j)].seq, 6u);
    EXPECT_TRUE(skipped.empty());
}

// ---- Follower ----

class StreamFollowing : public ::testing::Test {
protected:
    StreamOptions o;
    std::array<JointSetpoint, 2> out{};
    JointSetpoint at(const StreamFollower& f, double t, std::size_t k = 0) {
        f.evaluate(t, std::span<JointSetpoint>(out.data(), 2));
        return out[k];
    }
};

TEST_F(StreamFollowing, HoldsTheStartPoseUntilTheFirstSetpoint) {
    StreamFollower f(o, 2);
    const double q0[2] = {0.3, -0.4};
    f.start(q0);
    EXPECT_EQ(f.mode(5.0), StreamMode::waiting);
    EXPECT_EQ(at(f, 5.0, 1).position, -0.4);
    EXPECT_EQ(at(f, 5.0, 1).velocity, 0.0);
}

TEST_F(StreamFollowing, ExtrapolatesBetweenSetpoints) {
    StreamFollower f(o, 2);
    const double q0[2] = {0.0, 0.0};
    f.start(q0);
    const StreamVerdict v = f.take(setpoint(1, 10.0, {{0.001, 0.1, 2.0}, {0, 0, 0}}), 1.0);
    ASSERT_TRUE(v.taken) << v.reason;
    EXPECT_EQ(f.mode(1.0), StreamMode::streaming);
    // Within the horizon: the set-point's own quadratic, exactly (up to rounding, 1e-15).
    const double dt = 0.01;
    const JointSetpoint a = at(f, 1.0 + dt);
    EXPECT_NEAR(a.position, 0.001 + 0.1 * dt + 0.5 * 2.0 * dt * dt, 1e-15);
    EXPECT_NEAR(a.velocity, 0.1 + 2.0 * dt, 1e-15);
    EXPECT_EQ(a.acceleration, 2.0);
    // Past it: constant velocity from the horizon's state.
    const double h = kAccelerationHorizon, dt2 = 0.05;
    const JointSetpoint b = at(f, 1.0 + dt2);
    EXPECT_NEAR(b.velocity, 0.1 + 2.0 * h, 1e-15);
    EXPECT_NEAR(b.position, 0.001 + 0.1 * h + h * h + (0.1 + 2.0 * h) * (dt2 - h), 1e-15);
    EXPECT_EQ(b.acceleration, 0.0);
}

TEST_F(StreamFollowing, RefusesJumpsAndStaleStamps) {
    StreamFollower f(o, 2);
    const double q0[2] = {0.5, 0.5};
    f.start(q0);
    const StreamVerdict far = f.take(setpoint(1, 0.0, {{0.5, 0, 0}, {0.5 + 1.5 * o.max_step, 0, 0}}), 0.1);
    EXPECT_FALSE(far.taken);
    EXPECT_EQ(far.reason.view().rfind("step: joint 2", 0), 0u) << far.reason;
    EXPECT_EQ(f.mode(0.1), StreamMode::waiting) << "a refused set-point does not start the stream";
    EXPECT_EQ(at(f, 0.2, 1).position, 0.5) << "and does not move the arm";
    const StreamVerdict fast = f.take(setpoint(2, 0.0, {{0.5, 1.5 * o.max_velocity_step, 0}, {0.5, 0, 0}}), 0.1);
    EXPECT_FALSE(fast.taken);
    EXPECT_NE(fast.reason.find("max velocity step"), std::string::npos) << fast.reason;
    ASSERT_TRUE(f.take(setpoint(3, 0.0, {{0.5 + 0.5 * o.max_step, 0, 0}, {0.5, 0, 0}}), 0.1).taken);
    const StreamVerdict stale = f.take(setpoint(4, 0.0, {{0.5 + 0.5 * o.max_step, 0, 0}, {0.5, 0, 0}}), 0.101);
    EXPECT_FALSE(stale.taken);
    EXPECT_EQ(stale.reason.view().rfind("stale", 0), 0u) << stale.reason;
}

// Set-points that arrive late by varying amounts (0-3 ms on a 5 ms floor) must not move q_d:
// each is placed at its own stamp on the master's clock (the smallest delay seen) and
// extrapolated from there. A constant-velocity stream then gives q_d(t) = v (t − t0 − 5 ms) in
// every cycle, off by at most what the delay estimate's leak adds between two set-points on the
// floor (1e-3 · 16 ms · v = 8 µrad); without the mapping the error would be v · 3 ms = 1.5 mrad.
TEST_F(StreamFollowing, ArrivalJitterDoesNotMoveTheMotion) {
    StreamFollower f(o, 2);
    const double q0[2] = {0.0, 0.0};
    f.start(q0);
    const double v = 0.1, t0 = 1.0, floor = 0.005;  // 0.1 rad/s: within the velocity step from rest
    const int jitter_ms[4] = {0, 1, 3, 2};
    std::vector<std::pair<double, StreamSetpoint>> arrivals;  // (cycle time it is taken, set-point)
    for (int i = 0; i < 100; ++i) {
        const double tc = 0.004 * i;  // 250 Hz, stamped with the client's clock
        const double arrive = t0 + tc + floor + 1e-3 * jitter_ms[i % 4];
        arrivals.push_back({arrive, setpoint(static_cast<std::uint64_t>(i + 1), tc, {{v * tc, v, 0.0}, {0, 0, 0}})});
    }
    std::size_t next = 0;
    double worst = 0.0;
    for (int m = 0; m < 400; ++m) {
        const double t = t0 + 1e-3 * m;
        const StreamSetpoint* newest = nullptr;
        while (next < arrivals.size() && arrivals[next].first <= t + 1e-9) newest = &arrivals[next++].second;
        if (newest) ASSERT_TRUE(f.take(*newest, t).taken) << "cycle " << m;
        if (t >= t0 + floor) worst = std::max(worst, std::abs(at(f, t).position - v * (t - t0 - floor)));
    }
    EXPECT_LE(worst, kOffsetLeak * 0.016 * v + 1e-12);
}

// A stream that stops: the arm follows the extrapolation up to the timeout, then comes to rest
// within the acceleration limit with no jump in position or velocity, and stays there.
TEST_F(StreamFollowing, TimeoutStopsSmoothlyAndHolds) {
    o.max_velocity_step = 2.0;  // start moving at once (from rest the default allows 0.2 rad/s)
    StreamFollower f(o, 2);
    const double q0[2] = {0.0, 1.0};
    f.start(q0);
    const double v = 1.0, t0 = 2.0;  // rad/s: fast enough that the stop takes longer than kMinStop
    ASSERT_TRUE(f.take(setpoint(1, 0.0, {{0.0, v, 0.0}, {1.0, -v, 0.0}}), t0).taken);
    const double t1 = t0 + o.timeout_s;
    EXPECT_EQ(f.mode(t1 - 1e-6), StreamMode::streaming);
    EXPECT_EQ(f.mode(t1 + 1e-6), StreamMode::holding);
    // No jump at the timeout: both sides within what 2 µs of motion at v explain (plus rounding).
    const JointSetpoint before = at(f, t1 - 1e-6), after = at(f, t1 + 1e-6);
    EXPECT_NEAR(before.position, after.position, 2e-6 * v + 1e-12);
    EXPECT_NEAR(before.velocity, after.velocity, 1e-6);
    // T = 1.5 |v| / a_max (above kMinStop here); the stop travels v T / 2.
    const double T = 1.5 * v / o.max_acceleration;
    ASSERT_GT(T, kMinStop);
    EXPECT_NEAR(f.stop_end(), t1 + T, 1e-12);
    const double q1 = v * o.timeout_s;
    EXPECT_NEAR(at(f, t1 + T).position, q1 + 0.5 * v * T, 1e-12);
    EXPECT_EQ(at(f, t1 + T + 1.0).velocity, 0.0);
    EXPECT_NEAR(at(f, t1 + T + 1.0, 1).position, 1.0 - q1 - 0.5 * v * T, 1e-12);
    // Sampled every 0.1 ms: |q̈| ≤ a_max, q̇ monotone towards 0, and q̇ the derivative of q
    // (a central difference is off by h²/6 · |q‴|, and |q‴| ≤ 6|v|/T² on the stop: 10 % over that).
    double last_v = v, peak = 0.0;
    const double h = 1e-4;
    const double fd_tol = 1.1 * h * h * v / (T * T);
    for (double t = t1; t <= t1 + T; t += h) {
        const JointSetpoint s = at(f, t);
        peak = std::max(peak, std::abs(s.acceleration));
        EXPECT_LE(s.velocity, last_v + 1e-12);
        EXPECT_GE(s.velocity, -1e-12);
        last_v = s.velocity;
        if (t > t1 + h && t < t1 + T - h)
            EXPECT_NEAR((at(f, t + h).position - at(f, t - h).position) / (2 * h), s.velocity, fd_tol);
    }
    EXPECT_LE(peak, o.max_acceleration * (1.0 + 1e-9));
    EXPECT_GT(peak, 0.99 * o.max_acceleration) << "the stop uses the allowed deceleration";
}

TEST_F(StreamFollowing, AStreamAtRestStopsOverTheShortestStop) {
    StreamFollower f(o, 2);
    const double q0[2] = {0.0, 0.0};
    f.start(q0);
    ASSERT_TRUE(f.take(setpoint(1, 0.0, {{0.001, 0, 0}, {0, 0, 0}}), 0.0).taken);
    EXPECT_NEAR(f.stop_end(), o.timeout_s + kMinStop, 1e-12);
    EXPECT_EQ(at(f, 10.0).position, 0.001);
}

TEST(StreamTrajectory, StreamKindUsesTheFollowerAndChecksItsOptions) {
    TrajectoryOptions o;
    o.kind = TrajectoryKind::stream;
    Trajectory tr(o, 3);
    ASSERT_NE(tr.stream(), nullptr);
    const double q0[3] = {0.1, 0.2, 0.3};
    tr.start(q0);
    std::array<JointSetpoint, 3> out{};
    tr.evaluate(1.0, out);
    EXPECT_EQ(out[2].position, 0.3);
    o.stream.timeout_s = 0.0;
    EXPECT_THROW(Trajectory(o, 3), std::invalid_argument);
    o.stream.timeout_s = 0.1;
    o.stream.max_step = -1.0;
    EXPECT_THROW(Trajectory(o, 3), std::invalid_argument);
    TrajectoryOptions sine;
    sine.kind = TrajectoryKind::sine;
    EXPECT_EQ(Trajectory(sine, 3).stream(), nullptr);
}

// ---- The socket thread and the client library, end to end on one socket ----

TEST(StreamServerClient, HelloLimitsRepliesAndRefusals) {
    const std::string path =
        (std::filesystem::temp_directory_path() / ("vdc-stream-test-" + std::to_string(::getpid()) + ".sock")).string();
    StreamOptions o;
    o.socket = path;
    StreamServer server(o);
    server.configure(1000.0, demo_limits(2));
    vdc::stream::StreamClient client(path, std::chrono::seconds(5));
    EXPECT_EQ(client.info().joints, 2u);
    EXPECT_EQ(client.info().rate_hz, 1000.0);
    EXPECT_EQ(client.info().timeout_s, o.timeout_s);
    ASSERT_EQ(client.info().limits.size(), 2u);
    EXPECT_EQ(client.info().limits[1].position_max, 2.9);

    // The cycle's side: a state, then it takes what the socket thread passed.
    StreamNotice state;
    state.kind = StreamNoticeKind::state;
    state.mode = StreamMode::waiting;
    state.n = 2;
    state.q[0] = 0.25;
    server.notify(state);
    const vdc::stream::ArmState pose = client.wait_for_pose(std::chrono::seconds(5));
    EXPECT_EQ(pose.mode, "waiting");
    EXPECT_EQ(pose.q, (std::vector<double>{0.25, 0.0}));

    const vdc::stream::JointTarget good[2] = {{0.25, 0.0, 0.0}, {0.0, 0.1, 0.0}};
    const vdc::stream::JointTarget bad[2] = {{3.5, 0.0, 0.0}, {0.0, 0.0, 0.0}};
    const std::uint64_t s1 = client.send(0.01, good);
    const std::uint64_t s2 = client.send(0.02, bad);
    StreamSetpoint got;
    const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(5);
    while (!server.pop_setpoint(got) && std::chrono::steady_clock::now() < until)
        std::this_thread::sleep_for(std::chrono::milliseconds(1));
    EXPECT_EQ(got.seq, s1);
    EXPECT_EQ(got.joint[1].velocity, 0.1);
    StreamNotice ack;
    ack.kind = StreamNoticeKind::ack;
    ack.client = got.client;
    ack.seq = got.seq;
    server.notify(ack);
    std::vector<vdc::stream::Reply> replies;
    while (replies.size() < 2 && std::chrono::steady_clock::now() < until) {
        client.poll(std::chrono::milliseconds(10));
        for (auto& r : client.take_replies()) replies.push_back(r);
    }
    ASSERT_EQ(replies.size(), 2u);
    // The refusal comes straight from the socket thread, the ACK through the cycle's ring:
    // either may be written first.
    if (replies[0].kind == vdc::stream::Reply::ack) std::swap(replies[0], replies[1]);
    EXPECT_EQ(replies[0].kind, vdc::stream::Reply::reject);
    EXPECT_EQ(replies[0].seq, s2);
    EXPECT_EQ(replies[0].reason.rfind("position: joint 1", 0), 0u) << replies[0].reason;
    EXPECT_EQ(replies[1].kind, vdc::stream::Reply::ack);
    EXPECT_EQ(replies[1].seq, s1);
    EXPECT_FALSE(server.pop_setpoint(got)) << "the refused set-point never reaches the cycle";
    EXPECT_EQ(server.counters().received, 2u);
    EXPECT_EQ(server.counters().refused, 1u);
    EXPECT_EQ(server.last_refusal().rfind("position", 0), 0u);

    // A second client is turned away while the first streams.
    EXPECT_THROW(vdc::stream::StreamClient(path, std::chrono::seconds(1)), vdc::stream::StreamError);
    client.close();
    server.stop();
    EXPECT_FALSE(std::filesystem::exists(path)) << "the socket file is removed at the end";
}
