// Single-producer single-consumer ring: the real-time thread pushes, a non-RT thread pops.
// Lock-free and wait-free on both sides, storage allocated once at construction. A full ring
// drops the new record and counts it (the RT thread never waits for the logger).
#pragma once
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <new>
#include <type_traits>

namespace vdc::rt {

template <class T>
class SpscRing {
    static_assert(std::is_trivially_copyable_v<T>, "records are copied with no allocation");

public:
    // capacity is rounded up to a power of two.
    explicit SpscRing(std::size_t capacity) {
        std::size_t c = 1;
        while (c < capacity) c <<= 1;
        mask_ = c - 1;
        slots_ = std::make_unique<T[]>(c);
    }

    // Producer (RT thread). False if full: the record is dropped and counted.
    bool push(const T& item) noexcept {
        const std::uint64_t head = head_.load(std::memory_order_relaxed);
        if (head - tail_.load(std::memory_order_acquire) > mask_) {
            dropped_.fetch_add(1, std::memory_order_relaxed);
            return false;
        }
        slots_[head & mask_] = item;
        head_.store(head + 1, std::memory_order_release);
        return true;
    }

    // Consumer (non-RT thread). False if empty.
    bool pop(T& item) noexcept {
        const std::uint64_t tail = tail_.load(std::memory_order_relaxed);
        if (tail == head_.load(std::memory_order_acquire)) return false;
        item = slots_[tail & mask_];
        tail_.store(tail + 1, std::memory_order_release);
        return true;
    }

    std::size_t capacity() const noexcept { return mask_ + 1; }
    std::uint64_t dropped() const noexcept { return dropped_.load(std::memory_order_relaxed); }

private:
    std::unique_ptr<T[]> slots_;
    std::size_t mask_ = 0;
    alignas(64) std::atomic<std::uint64_t> head_{0};
    alignas(64) std::atomic<std::uint64_t> tail_{0};
    alignas(64) std::atomic<std::uint64_t> dropped_{0};
};

}  // namespace vdc::rt
