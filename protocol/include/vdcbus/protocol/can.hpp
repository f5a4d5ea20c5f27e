// CAN FD and classic CAN mapping (docs/protocol.md §6): 11-bit identifiers
// (function << 7 | node), the CAN_RAW_FILTER lists that follow from them, segmentation of a
// vdc message into 8- or 64-byte frames, and a reassembler that tolerates interleaving.
// Pure: the SocketCAN transport copies CanFrame into struct canfd_frame.
#pragma once
#include <array>
#include <cstddef>
#include <cstdint>
#include <span>

#include "vdcbus/protocol/error.hpp"
#include "vdcbus/protocol/message.hpp"

namespace vdc::proto {

constexpr std::uint8_t kCanFlagFd = 0x01;   // FDF: a CAN FD frame
constexpr std::uint8_t kCanFlagBrs = 0x02;  // bit-rate switch in the data phase
constexpr std::size_t kCanClassicData = 8;
constexpr std::size_t kCanFdData = 64;
constexpr std::uint8_t kCanNodeAll = 0x7F;
constexpr std::uint8_t kCanMaxNode = 126;
constexpr std::uint32_t kCanSffMask = 0x7FF;
constexpr std::uint32_t kCanFunctionMask = 0x780;
constexpr std::uint8_t kSegLast = 0x80;
constexpr std::size_t kMaxSegments = 128;

struct CanFrame {
    std::uint32_t id = 0;  // 11-bit identifier
    std::uint8_t flags = 0;
    std::uint8_t len = 0;  // data bytes (classic ≤ 8; FD one of 0-8,12,16,20,24,32,48,64)
    std::array<std::uint8_t, kCanFdData> data{};
};

enum class CanMode : std::uint8_t { classic, fd };

enum class CanFunction : std::uint8_t {
    state_command = 0,
    status_report = 1,
    d = 2,
    b = 3,
    a_request = 4,
    a_reply = 5,
    c_reply = 6,
    mgmt_request = 7,
    mgmt_reply = 8,
};

CanFunction can_function(MsgType t);
// vdc address → CAN node: 1…126 as is, 0xFF → 0x7F, 0 → 0; 127…254 → bad_address.
Decoded<std::uint8_t> can_node(std::uint8_t address);
constexpr std::uint32_t can_id(CanFunction f, std::uint8_t node) {
    return (static_cast<std::uint32_t>(f) << 7) | (node & 0x7Fu);
}
constexpr std::uint8_t can_id_node(std::uint32_t id) { return static_cast<std::uint8_t>(id & 0x7Fu); }
constexpr std::uint8_t can_id_function(std::uint32_t id) { return static_cast<std::uint8_t>((id >> 7) & 0x0Fu); }
// Who sends on an identifier (§6.2): the master sends functions 0, 2, 3, 4 and 7, a module the rest.
constexpr bool can_id_from_master(std::uint32_t id) {
    const std::uint8_t f = can_id_function(id);
    return f == 0 || f == 2 || f == 3 || f == 4 || f == 7;
}
// The identifier a vdc message goes out on (from its header's type and address). The view
// form takes decode_message's result and does not compute the CRC again.
Decoded<std::uint32_t> can_id_for_message(const MessageView& msg);
Decoded<std::uint32_t> can_id_for_message(std::span<const std::uint8_t> msg);

struct CanFilter {
    std::uint32_t id = 0;
    std::uint32_t mask = 0;
};
constexpr std::size_t kModuleFilterCount = 7;
constexpr std::size_t kMasterFilterCount = 4;
std::array<CanFilter, kModuleFilterCount> can_filters_for_module(std::uint8_t node);
std::array<CanFilter, kMasterFilterCount> can_filters_for_master();
constexpr bool can_filter_match(const CanFilter& f, std::uint32_t id) { return (id & f.mask) == (f.id & f.mask); }

// Smallest valid CAN FD data length ≥ n (n ≤ 64).
std::uint8_t canfd_round_length(std::size_t n);
// Number of frames a message of `bytes` takes.
constexpr std::size_t can_segment_count(std::size_t bytes, CanMode mode) {
    const std::size_t per = (mode == CanMode::fd ? kCanFdData : kCanClassicData) - 1;
    return bytes == 0 ? 1 : (bytes + per - 1) / per;
}

// Cut `msg` into frames on `id`. Writes the frames into `out`; Encoded::length = frame count.
Encoded can_segment(std::span<const std::uint8_t> msg, std::uint32_t id, CanMode mode, std::span<CanFrame> out);

// Reassembles segmented messages, one slot per identifier in progress. The span a completed
// push returns stays valid until the next push or abandon_all.
class CanReassembler {
public:
    static constexpr std::size_t kSlots = 32;
    static constexpr std::size_t kSlotBytes = 1024;

    enum class Status : std::uint8_t { incomplete, complete, error };
    struct Result {
        Status status = Status::incomplete;
        Error error = Error::ok;
        std::uint32_t id = 0;
        std::span<const std::uint8_t> message{};
    };
    Result push(const CanFrame& frame);
    // Drop every partial message (cycle watchdog), counting each as lost.
    void abandon_all();

    std::uint64_t messages_completed() const { return completed_; }
    std::uint64_t messages_lost() const { return lost_; }

private:
    struct Slot {
        bool active = false;
        std::uint32_t id = 0;
        std::uint8_t next_index = 0;
        std::size_t length = 0;
        std::array<std::uint8_t, kSlotBytes> data{};
    };
    Slot* find(std::uint32_t id);
    Slot* claim(std::uint32_t id);
    std::array<Slot, kSlots> slots_{};
    std::uint64_t completed_ = 0;
    std::uint64_t lost_ = 0;
};

}  // namespace vdc::proto
