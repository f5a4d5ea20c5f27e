#include "lane.hpp"

#include <algorithm>
#include <cmath>

namespace vdc::impair {

Lane::Lane(const ImpairSpec& spec, std::uint64_t seed, std::size_t capacity, std::size_t latency_samples)
    : spec_(spec), rng_(seed), buffers_(capacity * kFrameBytes), lens_(capacity, 0), late_max_(latency_samples) {
    free_.reserve(capacity);
    for (std::size_t i = capacity; i-- > 0;) free_.push_back(static_cast<std::uint32_t>(i));
    heap_.reserve(capacity);
    late_.reserve(latency_samples);
}

std::span<std::uint8_t> Lane::receive_buffer() noexcept {
    if (free_.empty()) return {};
    return {buffers_.data() + std::size_t{free_.back()} * kFrameBytes, kFrameBytes};
}

void Lane::push(std::int64_t release_ns, std::uint32_t slot, bool reorder) noexcept {
    heap_.push_back(Entry{release_ns, seq_++, slot, reorder});  // capacity = slots: never reallocates
    std::push_heap(heap_.begin(), heap_.end(), later);
}

void Lane::refuse_full() noexcept {
    ++c_.received;
    ++c_.queue_full;
    for (int i = 0; i < 6; ++i) rng_();  // the same draws as accept(): the pattern stays the seed's
}

void Lane::accept(std::size_t length, std::int64_t rx_ns) noexcept {
    ++c_.received;
    // Six draws for every frame, in this order, whatever is used.
    const double u_drop = uniform();
    const double u_corrupt = uniform();
    const std::uint64_t bit_draw = rng_();
    const double u_dup = uniform();
    const double u_jitter = uniform();
    const double u_reorder = uniform();
    if (free_.empty()) {
        ++c_.queue_full;
        return;
    }
    if (length > kFrameBytes) {
        ++c_.oversize;
        return;
    }
    if (u_drop * 100.0 < spec_.drop_pct) {
        ++c_.dropped;
        return;
    }
    const std::uint32_t slot = free_.back();
    free_.pop_back();
    lens_[slot] = static_cast<std::uint32_t>(length);
    std::uint8_t* frame = buffers_.data() + std::size_t{slot} * kFrameBytes;
    constexpr std::size_t kEthHeader = 14;
    if (u_corrupt * 100.0 < spec_.corrupt_pct && length > kEthHeader) {
        const std::uint64_t bit = bit_draw % ((length - kEthHeader) * 8);
        frame[kEthHeader + bit / 8] ^= static_cast<std::uint8_t>(1u << (bit % 8));
        ++c_.corrupted;
    }
    std::int64_t delay = spec_.delay_ns;
    if (spec_.jitter_ns > 0)
        delay += std::llround((2.0 * u_jitter - 1.0) * static_cast<double>(spec_.jitter_ns));
    delay = std::max<std::int64_t>(delay, 0);
    if (delay > 0) ++c_.delayed;
    const bool reorder = u_reorder * 100.0 < spec_.reorder_pct;
    push(rx_ns + delay, slot, reorder);
    if (u_dup * 100.0 < spec_.dup_pct) {
        if (free_.empty()) {
            ++c_.queue_full;
            return;
        }
        const std::uint32_t copy = free_.back();
        free_.pop_back();
        lens_[copy] = lens_[slot];
        std::copy_n(frame, length, buffers_.data() + std::size_t{copy} * kFrameBytes);
        push(rx_ns + delay, copy, false);
        ++c_.duplicated;
    }
}

std::int64_t Lane::next_due() const noexcept {
    std::int64_t t = heap_.empty() ? kNever : heap_.front().release_ns;
    if (held_slot_ >= 0) t = std::min(t, held_since_ + kHoldMaxNs);
    return t;
}

}  // namespace vdc::impair
