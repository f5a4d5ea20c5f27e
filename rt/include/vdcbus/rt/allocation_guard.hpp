// Counts heap allocations made by the current thread while a guard is armed. Linked into
// test binaries only (rt/src/allocation_counter.cpp replaces global operator new), so a test
// can prove that a real-time loop allocates nothing after start-up.
#pragma once
#include <cstdint>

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

}  // namespace vdc::rt
