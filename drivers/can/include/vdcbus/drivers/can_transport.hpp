// SocketCAN transport (CAN_RAW): CAN FD (interface mtu 72) or classic CAN (mtu 16).
// Address::can_id carries the identifier in Linux's encoding (11-bit, or 29-bit | CAN_EFF_FLAG).
// A payload is one CAN frame's data: <= 8 bytes classic, <= 64 bytes FD (FD payloads are padded
// with zeros to the next valid FD length, 12/16/20/24/32/48/64, as a controller would).
// Longer messages are segmented by the protocol (protocol/include/vdcbus/protocol/can*.hpp).
#pragma once
#include <linux/can.h>
#include <sys/socket.h>

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "vdcbus/drivers/transport.hpp"

namespace vdc::drv {

struct CanFilter {
    std::uint32_t id = 0;    // can_id to match (with CAN_EFF_FLAG for 29-bit ids)
    std::uint32_t mask = 0;  // bits of can_id that must match (CAN_EFF_FLAG | CAN_EFF_MASK etc.)
};

struct CanConfig {
    std::string interface;            // e.g. "can0", "vcan0"
    bool fd = true;                   // CAN FD (needs interface mtu 72); false = classic CAN
    bool bitrate_switch = false;      // set CANFD_BRS on sent FD frames (data phase bitrate)
    // CAN_RAW_FILTER; empty = receive every identifier. CAN_EFF_FLAG | CAN_RTR_FLAG are ORed
    // into every mask, so (0x105, 0x7FF) passes standard data frame 0x105 only.
    std::vector<CanFilter> filters;
    // CAN_RAW_ERR_FILTER classes (linux/can/error.h); default: all of them.
    std::uint32_t error_mask = 0x1FFFFFFFU;
};

// Error frames seen since construction (they are counted, never returned by receive()).
struct CanBusErrors {
    std::uint64_t error_frames = 0;
    std::uint32_t last_class = 0;            // can_id & CAN_ERR_MASK of the last error frame
    std::array<std::uint8_t, 8> last_data{};  // its data bytes (controller/protocol details)
    std::int64_t last_realtime_ns = 0;
};
// "bus-off", "controller problem", ... for each bit set in an error class.
std::string describe_can_error_class(std::uint32_t error_class);

class CanTransport final : public Transport {
public:
    // Throws TransportError: no SocketCAN in the kernel, no such interface, not a CAN interface,
    // not FD-capable (mtu 16), not permitted.
    explicit CanTransport(const CanConfig& cfg);
    ~CanTransport() override;

    Status send(const Address& destination, std::span<const std::uint8_t> payload) noexcept override;
    Status receive(std::span<std::uint8_t> buffer, MonoNs deadline, Received& out) noexcept override;
    Status try_receive(std::span<std::uint8_t> buffer, Received& out) noexcept override;
    int wait_fd() const noexcept override { return fd_; }
    std::size_t drain() noexcept override;
    Counters counters() noexcept override { return c_; }
    std::size_t max_payload() const noexcept override { return cfg_.fd ? 64 : 8; }
    Address local_address() const noexcept override { return Address{}; }
    int last_errno() const noexcept override { return last_errno_; }

    const CanBusErrors& bus_errors() const noexcept { return errors_; }
    int mtu() const noexcept { return mtu_; }
    int fd() const noexcept { return fd_; }

private:
    using Rx = RxResult;
    Rx recv_one(std::span<std::uint8_t> buffer, Received& out) noexcept;
    Rx decode(const canfd_frame& f, msghdr& msg, std::size_t n, std::span<std::uint8_t> buffer, Received& out) noexcept;

    // Frames taken by one recvmmsg(), not yet handed out.
    static constexpr unsigned kBatch = 16;
    struct Batch {
        std::array<canfd_frame, kBatch> frames{};
        std::array<iovec, kBatch> iov{};
        std::array<mmsghdr, kBatch> msgs{};
        struct alignas(cmsghdr) Control {  // the receive timestamp and the drop count
            char bytes[CMSG_SPACE(sizeof(timespec)) + CMSG_SPACE(sizeof(std::uint32_t))];
        };
        std::array<Control, kBatch> ctrl{};
        unsigned count = 0, next = 0;
    };

    CanConfig cfg_;
    int fd_ = -1;
    int ifindex_ = 0;
    int mtu_ = 0;
    int last_errno_ = 0;
    std::uint32_t last_ovfl_ = 0;  // SO_RXQ_OVFL is cumulative per socket
    Counters c_{};
    CanBusErrors errors_{};
    Batch b_;
};

}  // namespace vdc::drv
