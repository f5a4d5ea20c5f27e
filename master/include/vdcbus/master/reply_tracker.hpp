// Reply bookkeeping for one exchange (A or C): who answered this cycle, how many cycles in a
// row each module has been silent, and when the hold budget is spent. Pure: no I/O, no clock.
//
// Hold rule (docs/master.md "Safety"): a module that misses a reply keeps its last value for
// at most hold_cycles consecutive cycles; the (hold_cycles + 1)-th consecutive miss makes it
// lost and the master stops the arm.
#pragma once
#include <array>
#include <cstddef>
#include <cstdint>

#include "vdcbus/master/limits.hpp"

namespace vdc::master {

class ReplyTracker {
public:
    void reset(std::size_t n) noexcept {
        n_ = n;
        seen_.fill(false);
        consecutive_.fill(0);
        total_.fill(0);
        outstanding_ = n;
    }
    // A new cycle: nobody has answered yet.
    void begin_cycle() noexcept {
        seen_.fill(false);
        outstanding_ = n_;
    }
    // Module index k (0-based) answered. False for a duplicate or an index out of range.
    bool mark(std::size_t k) noexcept {
        if (k >= n_ || seen_[k]) return false;
        seen_[k] = true;
        --outstanding_;
        return true;
    }
    bool seen(std::size_t k) const noexcept { return k < n_ && seen_[k]; }
    std::size_t outstanding() const noexcept { return outstanding_; }

    // Close the cycle: count misses. Returns the bit mask of modules that missed this cycle.
    std::uint64_t end_cycle() noexcept {
        static_assert(kMaxModules <= 64, "the mask has one bit per module");
        std::uint64_t mask = 0;
        for (std::size_t k = 0; k < n_; ++k) {
            if (seen_[k]) {
                consecutive_[k] = 0;
            } else {
                ++consecutive_[k];
                ++total_[k];
                mask |= std::uint64_t{1} << k;
            }
        }
        return mask;
    }
    // First module (lowest index) whose consecutive misses exceed hold_cycles, or -1.
    int lost(std::uint32_t hold_cycles) const noexcept {
        for (std::size_t k = 0; k < n_; ++k)
            if (consecutive_[k] > hold_cycles) return static_cast<int>(k);
        return -1;
    }
    // After a resume: misses before the hold do not count against the hold budget.
    void forget_misses() noexcept { consecutive_.fill(0); }
    // A module configured into a vacant position: its predecessor's misses are not its own.
    void forget_misses(std::size_t k) noexcept {
        if (k < n_) consecutive_[k] = 0;
    }
    std::uint32_t consecutive(std::size_t k) const noexcept { return consecutive_[k]; }
    std::uint64_t total(std::size_t k) const noexcept { return total_[k]; }

private:
    std::size_t n_ = 0;
    std::size_t outstanding_ = 0;
    std::array<bool, kMaxModules> seen_{};
    std::array<std::uint32_t, kMaxModules> consecutive_{};
    std::array<std::uint64_t, kMaxModules> total_{};
};

}  // namespace vdc::master
