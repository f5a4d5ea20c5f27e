// Counts heap allocations made by the current thread while a guard is armed. A binary counts
// when it links vdc_rt_allocation_counter (rt/src/allocation_counter.cpp replaces global
// operator new): the tests, and vdc-master, vdc-moduled and vdc-sim-arm, so that their
// real-time loops show in their reports that they allocate nothing after start-up.
#pragma once
#include <cstdint>

#include "vdcbus/rt/clock.hpp"

namespace vdc::rt {

// Allocations (operator new / new[] of any form) made by this thread since the process
// started. Only counts when the binary links vdc_rt_allocation_counter (0 otherwise).
std::uint64_t thread_allocation_count() noexcept;

class AllocationGuard {
public:
    AllocationGuard() noexcept : start_(thread_allocation_count()) {}
    std::uint64_t allocations() const noexcept { return thread_allocation_count() - start_; }

private:
    std::uint64_t start_;
};

// A guard that also remembers when its first allocation was seen: a loop calls check() once
// per pass (one thread-local read; the clock is read only on the first allocation), so a
// report can say in which pass, and how long after the guard was armed, the loop first
// allocated.
class AllocationWatch {
public:
    explicit AllocationWatch(std::int64_t armed_ns) noexcept : armed_ns_(armed_ns) {}
    void check(std::uint64_t pass) noexcept {
        if (!seen_ && guard_.allocations() != 0) {
            seen_ = true;
            first_pass_ = pass;
            first_after_ns_ = now_ns() - armed_ns_;
        }
    }
    std::uint64_t allocations() const noexcept { return guard_.allocations(); }
    bool seen() const noexcept { return seen_; }
    std::uint64_t first_pass() const noexcept { return first_pass_; }
    std::int64_t first_after_ns() const noexcept { return first_after_ns_; }

private:
    AllocationGuard guard_;
    std::int64_t armed_ns_;
    bool seen_ = false;
    std::uint64_t first_pass_ = 0;
    std::int64_t first_after_ns_ = 0;
};

}  // namespace vdc::rt
