#include <gtest/gtest.h>

#include <thread>
#include <vector>

#include "vdcbus/rt/allocation_guard.hpp"
#include "vdcbus/rt/realtime.hpp"
#include "vdcbus/rt/spsc_ring.hpp"

using namespace vdc::rt;

struct Record {
    std::uint64_t seq;
    double value;
};

TEST(SpscRing, DeliversEverythingInOrderAcrossThreads) {
    SpscRing<Record> ring(1024);
    constexpr std::uint64_t kCount = 200000;
    std::uint64_t refused = 0;  // the producer retries a refused push; each refusal is counted
    std::thread producer([&] {
        for (std::uint64_t i = 0; i < kCount;) {
            if (ring.push({i, i * 0.5})) {
                ++i;
            } else {
                ++refused;
                std::this_thread::yield();
            }
        }
    });
    std::uint64_t expected = 0;
    Record r{};
    while (expected < kCount) {
        if (ring.pop(r)) {
            ASSERT_EQ(r.seq, expected);
            ASSERT_EQ(r.value, expected * 0.5);
            ++expected;
        } else {
            std::this_thread::yield();
        }
    }
    producer.join();
    EXPECT_EQ(ring.dropped(), refused);
}

TEST(SpscRing, FullRingDropsAndCountsWithoutBlocking) {
    SpscRing<Record> ring(4);
    for (std::uint64_t i = 0; i < 10; ++i) ring.push({i, 0});
    EXPECT_EQ(ring.capacity(), 4u);
    EXPECT_EQ(ring.dropped(), 6u);
    Record r{};
    for (std::uint64_t i = 0; i < 4; ++i) {
        ASSERT_TRUE(ring.pop(r));
        EXPECT_EQ(r.seq, i);  // the oldest are kept, the newest dropped
    }
    EXPECT_FALSE(ring.pop(r));
}

TEST(SpscRing, PushAndPopDoNotAllocate) {
    SpscRing<Record> ring(64);
    AllocationGuard guard;
    Record r{};
    for (int i = 0; i < 1000; ++i) {
        ring.push({static_cast<std::uint64_t>(i), 1.0});
        ring.pop(r);
    }
    EXPECT_EQ(guard.allocations(), 0u);
}

TEST(AllocationGuard, SeesAnAllocation) {
    AllocationGuard guard;
    std::vector<int> v(100);
    asm volatile("" : : "g"(v.data()) : "memory");  // the storage escapes: not elided
    EXPECT_GE(guard.allocations(), 1u);
}

TEST(Realtime, SleepUntilNeverWakesEarly) {
    for (int i = 0; i < 20; ++i) {
        const auto deadline = now_ns() + 200'000;
        sleep_until_ns(deadline);
        EXPECT_GE(now_ns(), deadline);
    }
}
