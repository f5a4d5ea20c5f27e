#include "vdcbus/protocol/can.hpp"

#include <cstring>

namespace vdc::proto {

CanFunction can_function(MsgType t) {
    switch (t) {
        case MsgType::state_command: return CanFunction::state_command;
        case MsgType::status_report: return CanFunction::status_report;
        case MsgType::d: return CanFunction::d;
        case MsgType::b: return CanFunction::b;
        case MsgType::a_request: return CanFunction::a_request;
        case MsgType::a_reply: return CanFunction::a_reply;
        case MsgType::c_reply: return CanFunction::c_reply;
        case MsgType::discovery_request:
        case MsgType::descriptor_read_request:
        case MsgType::configure:
        case MsgType::diagnostics_request: return CanFunction::mgmt_request;
        case MsgType::discovery_reply:
        case MsgType::descriptor_read_reply:
        case MsgType::diagnostics_reply: return CanFunction::mgmt_reply;
    }
    return CanFunction::mgmt_request;
}

Decoded<std::uint8_t> can_node(std::uint8_t address) {
    if (address == kBroadcast) return {kCanNodeAll, Error::ok};
    if (address <= kCanMaxNode) return {address, Error::ok};
    return {0, Error::bad_address};
}

Decoded<std::uint32_t> can_id_for_message(const MessageView& m) {
    const Header& h = m.header;
    std::uint8_t address = h.address;
    // On CAN, B and D carry one package each; the identifier names that module.
    if ((h.type == MsgType::b || h.type == MsgType::d) && m.payload.size() >= 2) {
        if (m.payload[1] != 1) return {0, Error::bad_module_count};
        address = m.payload[0];
    }
    const Decoded<std::uint8_t> node = can_node(address);
    if (!node.ok()) return {0, node.error};
    return {can_id(can_function(h.type), node.value), Error::ok};
}

Decoded<std::uint32_t> can_id_for_message(std::span<const std::uint8_t> msg) {
    const Decoded<MessageView> m = decode_message(msg);
    if (!m.ok()) return {0, m.error};
    return can_id_for_message(m.value);
}

std::array<CanFilter, kModuleFilterCount> can_filters_for_module(std::uint8_t node) {
    const std::uint8_t k = node & 0x7Fu;
    return {{
        {can_id(CanFunction::state_command, k), kCanSffMask},
        {can_id(CanFunction::state_command, kCanNodeAll), kCanSffMask},
        {can_id(CanFunction::d, k), kCanSffMask},
        {can_id(CanFunction::b, k), kCanSffMask},
        {can_id(CanFunction::a_request, kCanNodeAll), kCanSffMask},
        {can_id(CanFunction::mgmt_request, k), kCanSffMask},
        {can_id(CanFunction::mgmt_request, kCanNodeAll), kCanSffMask},
    }};
}

std::array<CanFilter, kMasterFilterCount> can_filters_for_master() {
    return {{
        {can_id(CanFunction::status_report, 0), kCanFunctionMask},
        {can_id(CanFunction::a_reply, 0), kCanFunctionMask},
        {can_id(CanFunction::c_reply, 0), kCanFunctionMask},
        {can_id(CanFunction::mgmt_reply, 0), kCanFunctionMask},
    }};
}

std::uint8_t canfd_round_length(std::size_t n) {
    if (n <= 8) return static_cast<std::uint8_t>(n);
    for (const std::uint8_t l : {12, 16, 20, 24, 32, 48, 64})
        if (n <= l) return l;
    return 64;
}

Encoded can_segment(std::span<const std::uint8_t> msg, std::uint32_t id, CanMode mode, std::span<CanFrame> out) {
    const std::size_t per = (mode == CanMode::fd ? kCanFdData : kCanClassicData) - 1;
    const std::size_t n = can_segment_count(msg.size(), mode);
    if (n > kMaxSegments || (mode == CanMode::fd && msg.size() > CanReassembler::kSlotBytes)) return {0, 0, Error::too_long};
    if (out.size() < n) return {0, 0, Error::buffer_too_small};
    for (std::size_t i = 0; i < n; ++i) {
        CanFrame& f = out[i];
        const std::size_t off = i * per;
        const std::size_t chunk = msg.size() - off < per ? msg.size() - off : per;
        f = CanFrame{};
        f.id = id & kCanSffMask;
        f.flags = mode == CanMode::fd ? static_cast<std::uint8_t>(kCanFlagFd | kCanFlagBrs) : 0;
        f.data[0] = static_cast<std::uint8_t>(i | (i + 1 == n ? kSegLast : 0));
        if (chunk) std::memcpy(f.data.data() + 1, msg.data() + off, chunk);
        f.len = mode == CanMode::fd ? canfd_round_length(1 + chunk) : static_cast<std::uint8_t>(1 + chunk);
    }
    return {n, 0, Error::ok};
}

CanReassembler::Slot* CanReassembler::find(std::uint32_t id) {
    for (Slot& s : slots_)
        if (s.active && s.id == id) return &s;
    return nullptr;
}

CanReassembler::Slot* CanReassembler::claim(std::uint32_t id) {
    for (Slot& s : slots_)
        if (!s.active) {
            s.active = true;
            s.id = id;
            s.next_index = 0;
            s.length = 0;
            return &s;
        }
    return nullptr;
}

CanReassembler::Result CanReassembler::push(const CanFrame& frame) {
    Result r;
    r.id = frame.id;
    const std::size_t len = frame.len > kCanFdData ? kCanFdData : frame.len;
    if (len < 1) { r.status = Status::error; r.error = Error::bad_length; return r; }
    const std::uint8_t index = frame.data[0] & 0x7Fu;
    const bool last = (frame.data[0] & kSegLast) != 0;
    Slot* s = find(frame.id);
    if (index == 0) {
        if (s) ++lost_;  // the unfinished message on this identifier is lost
        else s = claim(frame.id);
        if (!s) { r.status = Status::error; r.error = Error::no_slot; return r; }
        s->next_index = 0;
        s->length = 0;
    } else if (!s) {
        ++lost_;
        r.status = Status::error;
        r.error = Error::segment_without_start;
        return r;
    } else if (index != s->next_index) {
        ++lost_;
        s->active = false;
        r.status = Status::error;
        r.error = Error::segment_out_of_order;
        return r;
    }
    const std::size_t chunk = len - 1;
    if (s->length + chunk > kSlotBytes) {
        ++lost_;
        s->active = false;
        r.status = Status::error;
        r.error = Error::too_long;
        return r;
    }
    std::memcpy(s->data.data() + s->length, frame.data.data() + 1, chunk);
    s->length += chunk;
    s->next_index = static_cast<std::uint8_t>(index + 1);
    if (!last) {
        if (s->next_index >= kMaxSegments) {
            ++lost_;
            s->active = false;
            r.status = Status::error;
            r.error = Error::too_long;
        }
        return r;
    }
    s->active = false;
    ++completed_;
    r.status = Status::complete;
    r.message = std::span<const std::uint8_t>(s->data.data(), s->length);
    return r;
}

void CanReassembler::abandon_all() {
    for (Slot& s : slots_)
        if (s.active) {
            s.active = false;
            ++lost_;
        }
}

}  // namespace vdc::proto
