// One direction of vdc-impair: the frames received on one interface, impaired as its SPEC says,
// waiting for their release time, then sent on the other. I/O-free (the caller receives into
// receive_buffer() and gives release() a send function), so tests drive it with frames of their
// own. Every buffer is allocated in the constructor: per frame nothing is allocated.
#pragma once
#include <algorithm>
#include <cstdint>
#include <limits>
#include <random>
#include <span>
#include <vector>

#include "spec.hpp"

namespace vdc::impair {

struct LaneCounters {
    std::uint64_t received = 0;    // frames taken off the interface (queue_full ones too)
    std::uint64_t forwarded = 0;   // frames sent on the other interface (duplicates too)
    std::uint64_t dropped = 0;     // drop=
    std::uint64_t duplicated = 0;  // dup= copies queued
    std::uint64_t reordered = 0;   // reorder= frames held back behind the next one
    std::uint64_t corrupted = 0;   // corrupt= frames with one bit flipped
    std::uint64_t delayed = 0;     // frames queued with a delay > 0
    std::uint64_t queue_full = 0;  // frames (or copies) lost because every buffer was taken
    std::uint64_t send_errors = 0; // send() refused
    std::uint64_t oversize = 0;    // frames longer than a buffer, not forwarded
};

class Lane {
public:
    static constexpr std::size_t kFrameBytes = 2048;  // a 1500-byte MTU frame with room to spare
    // A held-back frame goes alone when no other frame follows it within this time.
    static constexpr std::int64_t kHoldMaxNs = 10'000'000;
    static constexpr std::int64_t kNever = std::numeric_limits<std::int64_t>::max();

    // `capacity` frames in flight at most (queued, held or copied); `seed` starts this lane's
    // one draw sequence: every received frame takes the same six draws whatever happens to it,
    // so the n-th frame's fate depends on the seed and n only.
    Lane(const ImpairSpec& spec, std::uint64_t seed, std::size_t capacity, std::size_t latency_samples = 1 << 18);

    // Where to receive the next frame; empty when every buffer is taken (then receive into a
    // scratch buffer and call refuse_full()).
    std::span<std::uint8_t> receive_buffer() noexcept;
    // The frame of `length` bytes (the length the kernel reported: more than the buffer if it
    // was truncated) just received into receive_buffer(), at rx_ns.
    void accept(std::size_t length, std::int64_t rx_ns) noexcept;
    // A frame that found no buffer.
    void refuse_full() noexcept;

    // Sends every frame due at `now`: send(std::span<const std::uint8_t>) -> bool.
    template <class Send>
    void release(std::int64_t now, Send&& send);
    // When release() next has something to do (kNever: nothing queued or held).
    std::int64_t next_due() const noexcept;

    const LaneCounters& counters() const noexcept { return c_; }
    const ImpairSpec& spec() const noexcept { return spec_; }
    std::size_t capacity() const noexcept { return lens_.size(); }
    std::size_t in_flight() const noexcept { return capacity() - free_.size(); }
    // How late frames left after their release time, ns (the first latency_samples frames).
    const std::vector<double>& lateness_ns() const noexcept { return late_; }

private:
    struct Entry {
        std::int64_t release_ns;
        std::uint64_t seq;  // arrival order breaks ties: equal release times keep their order
        std::uint32_t slot;
        bool reorder;
    };
    static bool later(const Entry& x, const Entry& y) noexcept {
        return x.release_ns != y.release_ns ? x.release_ns > y.release_ns : x.seq > y.seq;
    }
    double uniform() noexcept { return static_cast<double>(rng_() >> 11) * 0x1.0p-53; }
    void push(std::int64_t release_ns, std::uint32_t slot, bool reorder) noexcept;
    template <class Send>
    void transmit(std::uint32_t slot, Send& send);

    ImpairSpec spec_;
    std::mt19937_64 rng_;
    std::vector<std::uint8_t> buffers_;
    std::vector<std::uint32_t> lens_;
    std::vector<std::uint32_t> free_;
    std::vector<Entry> heap_;
    std::uint64_t seq_ = 0;
    std::int64_t held_slot_ = -1;
    std::int64_t held_since_ = 0;
    std::vector<double> late_;
    std::size_t late_max_;
    LaneCounters c_;
};

template <class Send>
void Lane::transmit(std::uint32_t slot, Send& send) {
    const std::span<const std::uint8_t> frame(buffers_.data() + std::size_t{slot} * kFrameBytes, lens_[slot]);
    if (send(frame)) ++c_.forwarded;
    else ++c_.send_errors;
    free_.push_back(slot);
}

template <class Send>
void Lane::release(std::int64_t now, Send&& send) {
    while (!heap_.empty() && heap_.front().release_ns <= now) {
        std::pop_heap(heap_.begin(), heap_.end(), later);
        const Entry e = heap_.back();
        heap_.pop_back();
        if (e.reorder && held_slot_ < 0) {
            held_slot_ = e.slot;
            held_since_ = now;
            ++c_.reordered;
            continue;
        }
        if (late_.size() < late_max_) late_.push_back(static_cast<double>(now - e.release_ns));
        transmit(e.slot, send);
        if (held_slot_ >= 0) {
            transmit(static_cast<std::uint32_t>(held_slot_), send);
            held_slot_ = -1;
        }
    }
    if (held_slot_ >= 0 && now - held_since_ >= kHoldMaxNs) {
        transmit(static_cast<std::uint32_t>(held_slot_), send);
        held_slot_ = -1;
    }
}

}  // namespace vdc::impair
