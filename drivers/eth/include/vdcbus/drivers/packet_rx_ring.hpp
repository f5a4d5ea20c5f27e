// PACKET_RX_RING (TPACKET_V2): the kernel writes each received frame into a ring mapped into
// our memory, so taking a frame is a memory read instead of a recvmsg system call. Halves the
// system calls of a module's cycle and lets a spinning master see a reply within nanoseconds.
// Frames are released in order; the socket's poll() reports POLLIN while one is waiting.
#pragma once
#include <cstddef>
#include <cstdint>

namespace vdc::drv {

// One received frame as it lies in the ring (valid until release()).
struct RingFrame {
    const std::uint8_t* mac = nullptr;  // Ethernet header, then payload
    std::size_t captured = 0;           // bytes present at `mac` (less than `wire` if truncated)
    std::size_t wire = 0;               // length on the wire, from the Ethernet header on
    std::int64_t realtime_ns = 0;       // kernel arrival time, CLOCK_REALTIME
};

class PacketRxRing {
public:
    PacketRxRing() = default;
    PacketRxRing(const PacketRxRing&) = delete;
    PacketRxRing& operator=(const PacketRxRing&) = delete;
    ~PacketRxRing();

    // Sets TPACKET_V2 and maps a ring of at least `frames` slots, each large enough for an
    // Ethernet frame of `mtu` payload bytes. Returns 0 or an errno; on failure no ring is attached
    // (the socket may stay on TPACKET_V2, which recvmsg ignores; EthTransport throws anyway).
    int attach(int fd, std::size_t frames, int mtu) noexcept;
    bool attached() const noexcept { return base_ != nullptr; }

    // The oldest frame the kernel has handed over, if any; release() gives its slot back.
    bool peek(RingFrame& out) const noexcept;
    void release() noexcept;

    std::size_t frames() const noexcept { return frames_; }
    std::size_t frame_size() const noexcept { return frame_size_; }

private:
    std::uint8_t* slot(std::size_t i) const noexcept { return base_ + i * frame_size_; }

    std::uint8_t* base_ = nullptr;
    std::size_t bytes_ = 0;
    std::size_t frames_ = 0;
    std::size_t frame_size_ = 0;
    std::size_t head_ = 0;
};

}  // namespace vdc::drv
