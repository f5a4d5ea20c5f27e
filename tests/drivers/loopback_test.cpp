// Unit tests of the in-process loopback bus: the semantics the master/daemon logic relies on
// (fan-out, unicast back to the master, filtering, deadlines, bounded queues, counters).
#include <gtest/gtest.h>

#include <array>
#include <thread>

#include "vdcbus/drivers/loopback.hpp"

using namespace vdc::drv;
using vdc::rt::now_ns;

namespace {
constexpr MonoNs kMs = 1'000'000;
// Deadline tolerance: never early (the contract); late by at most 20 ms. docs/design-notes.md: HZ=250
// (4 ms ticks), non-RT kernel, cyclictest max "several ms" on this shared 2-core VM; 20 ms is
// five ticks, so only a real bug (a missed wake-up, a relative/absolute mix-up) exceeds it.
constexpr MonoNs kLateTolerance = 20 * kMs;

std::array<std::uint8_t, 4> frame(std::uint8_t a) { return {a, 1, 2, 3}; }
}  // namespace

TEST(LoopbackBus, PairDeliversPayloadSourceAndTimestamp) {
    LoopbackBus bus;  // one module: a pair
    const MonoNs before = now_ns();
    const auto f = frame(7);
    ASSERT_EQ(bus.master().send(Address{bus.group(), 0}, f), Status::ok);
    std::array<std::uint8_t, 64> buf{};
    Received rx;
    ASSERT_EQ(bus.module(0).receive(buf, before + 100 * kMs, rx), Status::ok);
    EXPECT_EQ(rx.length, 4u);
    EXPECT_EQ(rx.wire_length, 4u);
    EXPECT_EQ(buf[0], 7);
    EXPECT_EQ(buf[3], 3);
    EXPECT_EQ(rx.source, bus.master().local_address());
    EXPECT_EQ(rx.destination.mac, bus.group());
    EXPECT_GE(rx.kernel_monotonic_ns, before);
    EXPECT_LE(rx.kernel_monotonic_ns, now_ns());
    EXPECT_EQ(bus.master().counters().sent, 1u);
    EXPECT_EQ(bus.module(0).counters().received, 1u);
}

TEST(LoopbackBus, MasterBroadcastReachesEveryModuleRepliesOnlyTheMaster) {
    LoopbackConfig cfg;
    cfg.modules = 4;
    LoopbackBus bus(cfg);
    std::array<std::uint8_t, 64> buf{};
    Received rx;
    constexpr int rounds = 10;
    for (int r = 0; r < rounds; ++r) {
        const auto req = frame(static_cast<std::uint8_t>(r));
        ASSERT_EQ(bus.master().send(Address{bus.group(), 0}, req), Status::ok);
        for (std::size_t m = 0; m < bus.module_count(); ++m) {
            ASSERT_EQ(bus.module(m).receive(buf, now_ns() + 100 * kMs, rx), Status::ok);
            EXPECT_EQ(buf[0], r);
            const auto rep = frame(static_cast<std::uint8_t>(100 + m));
            ASSERT_EQ(bus.module(m).send(bus.master().local_address(), rep), Status::ok);
        }
        for (std::size_t m = 0; m < bus.module_count(); ++m) {
            ASSERT_EQ(bus.master().receive(buf, now_ns() + 100 * kMs, rx), Status::ok);
            EXPECT_EQ(buf[0], 100 + m);
            EXPECT_EQ(rx.source, bus.module(m).local_address());
        }
    }
    // No module ever sees another module's reply.
    for (std::size_t m = 0; m < bus.module_count(); ++m) {
        EXPECT_EQ(bus.module(m).receive(buf, now_ns() + 5 * kMs, rx), Status::timed_out);
        const Counters c = bus.module(m).counters();
        EXPECT_EQ(c.received, static_cast<std::uint64_t>(rounds));
        EXPECT_EQ(c.sent, static_cast<std::uint64_t>(rounds));
        EXPECT_EQ(c.filtered, 0u);
    }
    EXPECT_EQ(bus.master().counters().received, rounds * bus.module_count());
    EXPECT_EQ(bus.master().counters().sent, static_cast<std::uint64_t>(rounds));
}

TEST(LoopbackBus, UnicastToOneModuleIsFilteredByTheOthers) {
    LoopbackConfig cfg;
    cfg.modules = 3;
    LoopbackBus bus(cfg);
    const auto f = frame(1);
    ASSERT_EQ(bus.master().send(bus.module(1).local_address(), f), Status::ok);
    std::array<std::uint8_t, 64> buf{};
    Received rx;
    EXPECT_EQ(bus.module(1).receive(buf, now_ns() + 50 * kMs, rx), Status::ok);
    EXPECT_EQ(bus.module(0).receive(buf, now_ns() + 5 * kMs, rx), Status::timed_out);
    EXPECT_EQ(bus.module(2).receive(buf, now_ns() + 5 * kMs, rx), Status::timed_out);
    EXPECT_EQ(bus.module(0).counters().filtered, 1u);
    EXPECT_EQ(bus.module(2).counters().filtered, 1u);
    EXPECT_EQ(bus.module(1).counters().filtered, 0u);
    // A foreign group is not ours either.
    ASSERT_EQ(bus.master().send(Address{{0x01, 0, 0x5e, 0, 0, 1}, 0}, f), Status::ok);
    EXPECT_EQ(bus.module(1).receive(buf, now_ns() + 5 * kMs, rx), Status::timed_out);
    EXPECT_EQ(bus.module(1).counters().filtered, 1u);
}

TEST(LoopbackBus, DeadlineNeverEarlyAndNotMuchLate) {
    LoopbackBus bus;
    std::array<std::uint8_t, 16> buf{};
    Received rx;
    for (MonoNs wait : {1 * kMs, 5 * kMs, 10 * kMs}) {
        const MonoNs deadline = now_ns() + wait;
        EXPECT_EQ(bus.module(0).receive(buf, deadline, rx), Status::timed_out);
        const MonoNs now = now_ns();
        EXPECT_GE(now, deadline) << "returned early";
        EXPECT_LE(now - deadline, kLateTolerance);
    }
    EXPECT_EQ(bus.module(0).counters().timed_out, 3u);
}

TEST(LoopbackBus, PastDeadlineStillReturnsQueuedFrame) {
    LoopbackBus bus;
    std::array<std::uint8_t, 16> buf{};
    Received rx;
    EXPECT_EQ(bus.module(0).receive(buf, now_ns() - kMs, rx), Status::timed_out);
    ASSERT_EQ(bus.master().send(Address{kBroadcastMac, 0}, frame(9)), Status::ok);
    EXPECT_EQ(bus.module(0).receive(buf, now_ns() - kMs, rx), Status::ok);
    EXPECT_EQ(buf[0], 9);
}

TEST(LoopbackBus, ReceiverWakesWhenAnotherThreadSends) {
    LoopbackBus bus;
    std::array<std::uint8_t, 16> buf{};
    Received rx;
    std::thread sender([&] {
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
        (void)bus.master().send(Address{bus.group(), 0}, frame(5));
    });
    // A long deadline: the frame, not the deadline, must end the wait.
    const MonoNs deadline = now_ns() + 5000 * kMs;
    EXPECT_EQ(bus.module(0).receive(buf, deadline, rx), Status::ok);
    EXPECT_LT(now_ns(), deadline);
    EXPECT_EQ(buf[0], 5);
    sender.join();
}

TEST(LoopbackBus, FullQueueDropsAndCountsOverflows) {
    LoopbackConfig cfg;
    cfg.queue_capacity = 4;
    LoopbackBus bus(cfg);
    for (int i = 0; i < 6; ++i) ASSERT_EQ(bus.master().send(Address{bus.group(), 0}, frame(i)), Status::ok);
    std::array<std::uint8_t, 16> buf{};
    Received rx;
    for (int i = 0; i < 4; ++i) {
        ASSERT_EQ(bus.module(0).receive(buf, now_ns(), rx), Status::ok);
        EXPECT_EQ(buf[0], i);  // the oldest frames are kept, the newest dropped
    }
    EXPECT_EQ(bus.module(0).receive(buf, now_ns(), rx), Status::timed_out);
    const Counters c = bus.module(0).counters();
    EXPECT_EQ(c.rx_queue_overflows, 2u);
    EXPECT_EQ(c.received + c.rx_queue_overflows, bus.master().counters().sent);
}

TEST(LoopbackBus, TruncationTooLargeAndDrain) {
    LoopbackConfig cfg;
    cfg.max_payload = 32;
    LoopbackBus bus(cfg);
    std::array<std::uint8_t, 32> big{};
    big[9] = 42;
    ASSERT_EQ(bus.master().send(Address{bus.group(), 0}, big), Status::ok);
    std::array<std::uint8_t, 33> too_big{};
    EXPECT_EQ(bus.master().send(Address{bus.group(), 0}, too_big), Status::too_large);
    EXPECT_EQ(bus.master().counters().send_errors, 1u);
    std::array<std::uint8_t, 10> small{};
    Received rx;
    EXPECT_EQ(bus.module(0).receive(small, now_ns(), rx), Status::truncated);
    EXPECT_EQ(rx.length, 10u);
    EXPECT_EQ(rx.wire_length, 32u);
    EXPECT_EQ(small[9], 42);
    for (int i = 0; i < 3; ++i) ASSERT_EQ(bus.master().send(Address{bus.group(), 0}, frame(0)), Status::ok);
    EXPECT_EQ(bus.module(0).drain(), 3u);
    EXPECT_EQ(bus.module(0).receive(small, now_ns(), rx), Status::timed_out);
    EXPECT_EQ(bus.module(0).counters().drained, 3u);
    EXPECT_EQ(bus.module(0).counters().truncated, 1u);
}

TEST(LoopbackBus, BadConfigSaysWhatIsAllowed) {
    LoopbackConfig cfg;
    cfg.modules = 0;
    try {
        LoopbackBus bus(cfg);
        FAIL() << "modules = 0 accepted";
    } catch (const TransportError& e) {
        EXPECT_EQ(e.kind(), TransportError::Kind::invalid_config);
        EXPECT_NE(std::string(e.what()).find("1..254"), std::string::npos) << e.what();
    }
    LoopbackBus bus;
    EXPECT_THROW(bus.module(1), std::out_of_range);
}
