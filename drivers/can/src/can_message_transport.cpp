#include "vdcbus/drivers/can_message_transport.hpp"

#include "vdcbus/drivers/can_transport.hpp"

#include <algorithm>
#include <cstring>

namespace vdc::drv {

namespace p = vdc::proto;

CanMessageTransport::CanMessageTransport(std::unique_ptr<Transport> frames, p::CanMode mode, std::uint32_t station)
    : frames_(std::move(frames)), mode_(mode), station_(station) {
    if (!frames_) throw TransportError(TransportError::Kind::invalid_config, EINVAL, "CanMessageTransport: no frame transport");
    const std::size_t need = mode_ == p::CanMode::fd ? p::kCanFdData : p::kCanClassicData;
    if (frames_->max_payload() < need)
        throw TransportError(TransportError::Kind::invalid_config, EINVAL,
                             "CanMessageTransport: the frame transport carries " + std::to_string(frames_->max_payload()) +
                                 " bytes a frame, " + (mode_ == p::CanMode::fd ? "CAN FD" : "classic CAN") + " needs " +
                                 std::to_string(need));
}

// On FD the last segment is padded up to a valid CAN FD length (at most 15 bytes: 49 → 64),
// and the reassembler keeps the padding, so the message itself must leave room for it.
std::size_t CanMessageTransport::max_payload() const noexcept {
    return mode_ == p::CanMode::fd ? p::CanReassembler::kSlotBytes - kFdPaddingMax
                                   : p::kMaxSegments * (p::kCanClassicData - 1);
}

Status CanMessageTransport::send(const Address&, std::span<const std::uint8_t> message) noexcept {
    if (message.size() > max_payload()) return Status::too_large;
    const p::Decoded<std::uint32_t> id = p::can_id_for_message(message);
    if (!id.ok()) {
        ++mc_.unsendable;
        return Status::io_error;
    }
    const p::Encoded seg = p::can_segment(message, id.value, mode_, tx_);
    if (!seg.ok()) {
        ++mc_.unsendable;
        return Status::too_large;
    }
    // Back to back on one identifier (§6.4): a frame that fails ends the message; the receiver
    // drops the partial one at the next index 0 on this identifier.
    for (std::size_t i = 0; i < seg.length; ++i) {
        const p::CanFrame& f = tx_[i];
        const Status s = frames_->send(Address{{}, f.id}, {f.data.data(), f.len});
        if (s != Status::ok) return s;
        ++mc_.segments_sent;
    }
    ++mc_.messages_sent;
    return Status::ok;
}

Status CanMessageTransport::take(const Received& r, std::span<std::uint8_t> buffer, Received& out) noexcept {
    ++mc_.segments_received;
    p::CanFrame f;
    f.id = r.source.can_id & p::kCanSffMask;
    f.flags = mode_ == p::CanMode::fd ? p::kCanFlagFd : 0;
    f.len = static_cast<std::uint8_t>(std::min<std::size_t>(r.length, p::kCanFdData));
    std::memcpy(f.data.data(), rx_.data(), f.len);
    const p::CanReassembler::Result res = reasm_.push(f);
    mc_.messages_lost = reasm_.messages_lost();
    if (res.status == p::CanReassembler::Status::error) {
        ++mc_.segment_errors;
        return Status::timed_out;  // nothing complete
    }
    if (res.status != p::CanReassembler::Status::complete) return Status::timed_out;
    // The sender's identity: the message must be one that goes out on the identifier it came on.
    const p::Decoded<std::uint32_t> id = p::can_id_for_message(res.message);
    if (!id.ok()) {
        ++mc_.undecodable;
        return Status::timed_out;
    }
    if (id.value != res.id) {
        ++mc_.identity_mismatch;
        return Status::timed_out;
    }
    const std::size_t n = std::min(res.message.size(), buffer.size());
    std::memcpy(buffer.data(), res.message.data(), n);
    out = r;
    out.length = n;
    out.wire_length = res.message.size();
    // Stations, not identifiers: the master's functions all name the master, a module's all its node.
    const std::uint32_t node = p::can_id_node(res.id);
    const bool from_master = p::can_id_from_master(res.id);
    out.source = Address{{}, from_master ? kCanMasterStation : node};
    out.destination = Address{{}, from_master ? node : kCanMasterStation};
    ++mc_.messages_received;
    return n < res.message.size() ? Status::truncated : Status::ok;
}

Status CanMessageTransport::receive(std::span<std::uint8_t> buffer, MonoNs deadline, Received& out) noexcept {
    for (;;) {
        Received r;
        const Status s = frames_->receive(rx_, deadline, r);
        if (s != Status::ok) return s;  // timed_out at the deadline, or the bus's error
        const Status t = take(r, buffer, out);
        if (t != Status::timed_out) return t;
    }
}

Status CanMessageTransport::try_receive(std::span<std::uint8_t> buffer, Received& out) noexcept {
    for (;;) {
        Received r;
        const Status s = frames_->try_receive(rx_, r);
        if (s != Status::ok) return s;
        const Status t = take(r, buffer, out);
        if (t != Status::timed_out) return t;
    }
}

std::size_t CanMessageTransport::drain() noexcept {
    reasm_.abandon_all();
    mc_.messages_lost = reasm_.messages_lost();
    return frames_->drain();
}

Counters CanMessageTransport::counters() noexcept {
    Counters c = frames_->counters();
    c.sent = mc_.messages_sent;
    c.received = mc_.messages_received;
    return c;
}

std::unique_ptr<CanMessageTransport> open_can_station(const std::string& interface, std::uint32_t station) {
    CanConfig cfg;
    cfg.interface = interface;
    cfg.fd = true;
    cfg.bitrate_switch = true;
    if (station == kCanMasterStation) {
        for (const p::CanFilter& f : p::can_filters_for_master()) cfg.filters.push_back({f.id, f.mask});
    } else {
        if (station < 1 || station > p::kCanMaxNode)
            throw TransportError(TransportError::Kind::invalid_config, EINVAL,
                                 "CAN node id " + std::to_string(station) + " on " + interface +
                                     ": allowed 1-" + std::to_string(p::kCanMaxNode));
        for (const p::CanFilter& f : p::can_filters_for_module(static_cast<std::uint8_t>(station)))
            cfg.filters.push_back({f.id, f.mask});
    }
    std::unique_ptr<CanTransport> frames;
    try {
        frames = std::make_unique<CanTransport>(cfg);
    } catch (const TransportError& e) {
        if (e.kind() != TransportError::Kind::not_fd_capable) throw;
        cfg.fd = cfg.bitrate_switch = false;  // a classic CAN interface (MTU 16)
        frames = std::make_unique<CanTransport>(cfg);
    }
    const p::CanMode mode = cfg.fd ? p::CanMode::fd : p::CanMode::classic;
    return std::make_unique<CanMessageTransport>(std::move(frames), mode, station);
}

}  // namespace vdc::drv
