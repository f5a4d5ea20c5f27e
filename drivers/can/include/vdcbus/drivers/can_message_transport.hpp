// Whole vdc messages over a CAN bus (docs/protocol.md §6), behind the Transport interface the
// master and the module daemon already use on Ethernet. send() cuts a message into segments on
// the identifier the protocol assigns it (§6.2: its type, and its address or, for B and D, the
// one module it carries) and sends them back to back; receive() feeds the frames to the
// reassembler and hands out each completed message.
//
// The identifier is the sender's identity on CAN, as the MAC is on Ethernet: a message whose
// own type and address do not give the identifier it arrived on is dropped and counted
// (identity_mismatch), so a module can answer only as itself. A received message's `source`
// and `destination` are stations (transport.hpp): a module's node id, kCanNodeAll, or
// kCanMasterStation, so that one station compares equal whatever function it sent on.
//
// The destination given to send() is not used: the identifier follows from the message.
// A lost segment costs its message only (the reassembler's next index 0 on that identifier, or
// drain(), drops the partial message). No allocation after construction; one owner thread.
#pragma once
#include <array>
#include <memory>
#include <string>

#include "vdcbus/drivers/transport.hpp"
#include "vdcbus/protocol/can.hpp"

namespace vdc::drv {

struct CanMessageCounters {
    std::uint64_t messages_sent = 0;
    std::uint64_t segments_sent = 0;
    std::uint64_t messages_received = 0;  // complete, identity checked, handed out
    std::uint64_t segments_received = 0;
    std::uint64_t segment_errors = 0;     // out of order, without a start, too long, no slot
    std::uint64_t messages_lost = 0;      // partial messages dropped (the reassembler's count)
    std::uint64_t identity_mismatch = 0;  // complete, but not a message of the identifier it came on
    std::uint64_t undecodable = 0;        // complete, but not a vdc message (CRC, header)
    std::uint64_t unsendable = 0;         // send(): no identifier for it (bad address, >1 package in B/D)
};

class CanMessageTransport final : public Transport {
public:
    // `frames` carries single CAN frames (CanTransport, FD or classic as `mode` says); `station`
    // is this end's own (local_address()): a module's node id, or kCanMasterStation.
    CanMessageTransport(std::unique_ptr<Transport> frames, proto::CanMode mode,
                        std::uint32_t station = kCanMasterStation);

    Status send(const Address& destination, std::span<const std::uint8_t> message) noexcept override;
    Status receive(std::span<std::uint8_t> buffer, MonoNs deadline, Received& out) noexcept override;
    Status try_receive(std::span<std::uint8_t> buffer, Received& out) noexcept override;
    int wait_fd() const noexcept override { return frames_->wait_fd(); }
    std::size_t drain() noexcept override;  // the frames queued, and every partial message
    Counters counters() noexcept override;  // the frame transport's, with messages in sent/received
    // The longest message: 1009 bytes on CAN FD (a 1024-byte reassembly slot less the last
    // frame's padding), 896 on classic CAN (128 × 7).
    static constexpr std::size_t kFdPaddingMax = 15;
    std::size_t max_payload() const noexcept override;
    Address local_address() const noexcept override { return Address{{}, station_}; }
    int last_errno() const noexcept override { return frames_->last_errno(); }

    const CanMessageCounters& message_counters() const noexcept { return mc_; }
    Transport& frames() noexcept { return *frames_; }
    proto::CanMode mode() const noexcept { return mode_; }

private:
    // One received frame into the reassembler; ok with `out` filled when it completed a message.
    Status take(const Received& r, std::span<std::uint8_t> buffer, Received& out) noexcept;

    std::unique_ptr<Transport> frames_;
    proto::CanMode mode_;
    std::uint32_t station_;
    proto::CanReassembler reasm_;
    std::array<proto::CanFrame, proto::kMaxSegments> tx_{};
    std::array<std::uint8_t, proto::kCanFdData> rx_{};
    CanMessageCounters mc_;
};

// The bus end of a station on SocketCAN interface `interface`: a CanTransport whose kernel
// filters pass what that station receives (§6.3: a module's 7 identifiers, or the master's 4
// functions), under a CanMessageTransport. CAN FD with the data-phase bit-rate switch when the
// interface is FD-capable (MTU 72), classic CAN when it is not (MTU 16). Throws TransportError
// as CanTransport does; a node outside 1-126 is invalid_config.
std::unique_ptr<CanMessageTransport> open_can_station(const std::string& interface, std::uint32_t station);

}  // namespace vdc::drv
