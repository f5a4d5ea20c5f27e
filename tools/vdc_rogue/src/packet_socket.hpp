// The rogue's edge to the bus: one AF_PACKET socket on one interface, promiscuous, receiving
// every frame of the protocol's EtherType that reaches the port (group frames, and unicast
// frames the bridge floods or diverts here), and sending whole Ethernet frames with whatever
// source MAC they carry. Needs CAP_NET_RAW.
#pragma once
#include <bitset>
#include <cstdint>
#include <span>
#include <stdexcept>
#include <string>

#include "vdcbus/protocol/ethernet.hpp"

namespace vdc::rogue {

struct SocketError : std::runtime_error {
    using std::runtime_error::runtime_error;
};

class PacketSocket {
public:
    // listen: promiscuous, receiving the EtherType, kernel time stamps. send_only: receives
    // nothing (a flood's socket: no copy of the bus comes back to it).
    enum class Mode : std::uint8_t { listen, send_only };
    // Throws SocketError naming the interface and the system's reason.
    PacketSocket(const std::string& interface, std::uint16_t ethertype, Mode mode = Mode::listen);
    PacketSocket(const PacketSocket&) = delete;
    PacketSocket& operator=(const PacketSocket&) = delete;
    ~PacketSocket();

    // Waits up to `timeout_us` for a frame that another station sent (our own sends are not
    // returned); its length, 0 on timeout, or -1 on an error (errno kept). `arrival_ns`: when
    // the kernel took it (CLOCK_REALTIME, SO_TIMESTAMPNS).
    long receive(std::span<std::uint8_t> buffer, int timeout_us, std::int64_t* arrival_ns) noexcept;
    // Sends one whole frame (Ethernet header included). False when the kernel refused it.
    bool send(std::span<const std::uint8_t> frame) noexcept;
    // Sends the frames with as few sendmmsg calls as the kernel allows (at most kMaxBatch); a
    // frame the kernel refuses (ENOBUFS when the link's backlog is full) is skipped, its bit set
    // in `refused`. Returns the frames sent.
    static constexpr std::size_t kMaxBatch = 1024;
    std::size_t send_batch(std::span<const std::span<const std::uint8_t>> frames,
                           std::bitset<kMaxBatch>& refused) noexcept;

    const proto::MacAddress& mac() const noexcept { return mac_; }

private:
    int fd_ = -1;
    int ifindex_ = 0;
    proto::MacAddress mac_{};
};

}  // namespace vdc::rogue
