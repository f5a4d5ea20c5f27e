// The frames a MasterNode call asks its edge to send, in order. Fixed capacity, filled in
// place (no allocation): one call sends at most one frame per module plus a few group frames.
#pragma once
#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>

#include "vdcbus/drivers/transport.hpp"
#include "vdcbus/master/limits.hpp"

namespace vdc::master {

struct TxFrame {
    drv::Address to{};  // the bus group, or one module's address
    std::size_t length = 0;
    std::array<std::uint8_t, kFrameBytes> bytes{};
    std::span<const std::uint8_t> message() const { return {bytes.data(), length}; }
};

constexpr std::size_t kMaxTxFrames = kMaxModules + 4;

class TxQueue {
public:
    TxQueue() : frames_(std::make_unique<std::array<TxFrame, kMaxTxFrames>>()) {}
    void clear() noexcept { n_ = 0; }
    // The next free frame, or nullptr when full (the caller counts that as an encode error).
    TxFrame* next() noexcept { return n_ < frames_->size() ? &(*frames_)[n_] : nullptr; }
    // Keep the frame next() returned, `length` bytes long, for `to`.
    void commit(const drv::Address& to, std::size_t length) noexcept {
        (*frames_)[n_].to = to;
        (*frames_)[n_].length = length;
        ++n_;
    }
    std::span<const TxFrame> frames() const noexcept { return {frames_->data(), n_}; }
    std::span<TxFrame> frames() noexcept { return {frames_->data(), n_}; }

private:
    std::unique_ptr<std::array<TxFrame, kMaxTxFrames>> frames_;
    std::size_t n_ = 0;
};

}  // namespace vdc::master
