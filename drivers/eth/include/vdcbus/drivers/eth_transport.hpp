// Raw Ethernet transport on AF_PACKET: one interface, one EtherType, one multicast group.
// The payload given to send() is everything after the 14-byte Ethernet header; the transport
// writes the header (destination, our MAC, EtherType) with a scatter-gather sendmsg, so nothing
// is copied or allocated per frame.
#pragma once
#include <cstdint>
#include <optional>
#include <string>

#include "vdcbus/drivers/packet_rx_ring.hpp"
#include "vdcbus/drivers/transport.hpp"

namespace vdc::drv {

struct EthConfig {
    std::string interface;                    // e.g. "vdcbus0" (see udev/)
    std::uint16_t ethertype = 0x88B5;         // IEEE local experimental (ProtocolConfig::ethertype)
    std::optional<MacAddress> group;          // bus multicast group to join (PACKET_ADD_MEMBERSHIP)
    std::size_t min_mtu = 0;                  // refuse interfaces with a smaller MTU (0 = no check)
    bool qdisc_bypass = true;                 // PACKET_QDISC_BYPASS: skip the qdisc layer on send
    int busy_poll_us = 0;                     // SO_BUSY_POLL (0 = off; >0 needs CAP_NET_ADMIN)
    int rcvbuf_bytes = 0;                     // SO_RCVBUF (0 = kernel default)
    // receive() first tries recvmsg, then waits (right for a master collecting a burst of
    // replies); false waits first: a module's frames come one at a time, so a read before the
    // wait would nearly always fail with EAGAIN, one wasted system call per frame.
    bool read_first = true;
    // SO_TIMESTAMPNS: Received::kernel_*_ns is the kernel's arrival time; false = the time
    // receive() returned (saves the control message on every frame). With the ring below the
    // kernel's time is in every slot anyway, so it is always used.
    bool kernel_timestamps = true;
    // > 0: receive through a PACKET_RX_RING of this many frames (packet_rx_ring.hpp) instead of
    // recvmsg: one system call less per frame. A burst longer than the ring is dropped and
    // counted in rx_queue_overflows, as a full socket queue is.
    std::size_t rx_ring_frames = 0;
};

class EthTransport final : public Transport {
public:
    // Throws TransportError (no such interface / not permitted / MTU too small / system).
    explicit EthTransport(const EthConfig& cfg);
    ~EthTransport() override;

    Status send(const Address& destination, std::span<const std::uint8_t> payload) noexcept override;
    Status receive(std::span<std::uint8_t> buffer, MonoNs deadline, Received& out) noexcept override;
    Status try_receive(std::span<std::uint8_t> buffer, Received& out) noexcept override;
    int wait_fd() const noexcept override { return fd_; }
    std::size_t drain() noexcept override;
    Counters counters() noexcept override;
    std::size_t max_payload() const noexcept override { return static_cast<std::size_t>(mtu_); }
    Address local_address() const noexcept override { return Address{mac_, 0}; }
    int last_errno() const noexcept override { return last_errno_; }

    const MacAddress& mac() const noexcept { return mac_; }
    int mtu() const noexcept { return mtu_; }
    int ifindex() const noexcept { return ifindex_; }
    int fd() const noexcept { return fd_; }
    const EthConfig& config() const noexcept { return cfg_; }

private:
    using Rx = RxResult;
    Rx recv_one(std::span<std::uint8_t> buffer, Received& out) noexcept;
    Rx ring_one(std::span<std::uint8_t> buffer, Received& out) noexcept;
    Rx take_one(std::span<std::uint8_t> buffer, Received& out) noexcept {
        return ring_.attached() ? ring_one(buffer, out) : recv_one(buffer, out);
    }
    bool is_ours(const std::uint8_t* dst) const noexcept;

    EthConfig cfg_;
    int fd_ = -1;
    int ifindex_ = 0;
    int mtu_ = 0;
    MacAddress mac_{};
    std::uint16_t ethertype_be_ = 0;
    int last_errno_ = 0;
    bool just_sent_ = false;  // receive() waits before reading (see receive())
    Counters c_{};
    PacketRxRing ring_;
};

}  // namespace vdc::drv
