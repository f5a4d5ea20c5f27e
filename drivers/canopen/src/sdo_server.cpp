#include "vdcbus/canopen/sdo_server.hpp"

#include <algorithm>
#include <cstring>

#include "vdcbus/canopen/cob_id.hpp"
#include "vdcbus/canopen/sdo_protocol.hpp"

namespace vdc::canopen {

using namespace sdo;

SdoServer::SdoServer(ObjectDictionary& od, std::uint8_t node, std::int64_t timeout_ns)
    : od_(od), node_(node), timeout_ns_(timeout_ns) {}

Frame SdoServer::abort(std::uint16_t index, std::uint8_t sub, AbortCode code) {
    state_ = State::idle;
    ++c_.aborts_sent;
    c_.last_abort = code;
    return abort_frame(cob::sdo_tx(node_), index, sub, code);
}

std::optional<Frame> SdoServer::on_request(const Frame& in, std::int64_t now_ns) {
    if (in.id != cob::sdo_rx(node_) || in.len == 0) return std::nullopt;
    Frame f = in;  // a short frame (cansend by hand) reads as zeros past its end
    for (std::size_t i = f.len; i < kFrameData; ++i) f.data[i] = 0;
    ++c_.requests;
    last_ns_ = now_ns;
    switch (command_specifier(f)) {
        case ccs_initiate_download: return initiate_download(f);
        case ccs_download_segment: return download_segment(f);
        case ccs_initiate_upload: return initiate_upload(f);
        case ccs_upload_segment: return upload_segment(f);
        case cs_abort:
            state_ = State::idle;
            ++c_.aborts_received;
            c_.last_abort = get_u32(&f.data[4]);
            return std::nullopt;
        default:  // block transfers and the reserved specifier 7
            return abort(frame_index(f), frame_sub(f), abort_code::command_specifier);
    }
}

std::optional<Frame> SdoServer::poll(std::int64_t now_ns) {
    if (state_ == State::idle || now_ns - last_ns_ < timeout_ns_) return std::nullopt;
    ++c_.timeouts;
    return abort(index_, sub_, abort_code::timeout);
}

Frame SdoServer::initiate_download(const Frame& f) {
    // A new initiate ends any transfer in progress (the client gave up on it).
    state_ = State::idle;
    const std::uint16_t index = frame_index(f);
    const std::uint8_t sub = frame_sub(f);
    const ObjectEntry* e = od_.find(index, sub);
    if (!e) return abort(index, sub, od_.has_index(index) ? abort_code::no_sub_index : abort_code::no_object);
    if (!writable(e->access)) return abort(index, sub, abort_code::write_read_only);
    const std::uint8_t b0 = f.data[0];
    if (b0 & expedited_bit) {
        std::size_t n = expedited_data;
        if (b0 & size_bit) n = expedited_data - ((b0 >> 2) & 3);
        else if (e->capacity < expedited_data && fixed_size(e->type) != 0) n = e->capacity;  // size not given
        if (const AbortCode c = od_.write(index, sub, {&f.data[4], n}); c != abort_code::none)
            return abort(index, sub, c);
        ++c_.downloads;
        return sdo_frame(cob::sdo_tx(node_), scs_initiate_download << 5, index, sub);
    }
    size_indicated_ = (b0 & size_bit) != 0;
    size_ = size_indicated_ ? get_u32(&f.data[4]) : 0;
    if (size_indicated_) {
        const bool fixed = fixed_size(e->type) != 0;
        if (fixed && size_ != e->capacity) return abort(index, sub, abort_code::length_mismatch);
        if (size_ > e->capacity) return abort(index, sub, abort_code::length_too_high);
    }
    state_ = State::downloading;
    index_ = index;
    sub_ = sub;
    toggle_ = false;
    offset_ = 0;
    return sdo_frame(cob::sdo_tx(node_), scs_initiate_download << 5, index, sub);
}

Frame SdoServer::download_segment(const Frame& f) {
    if (state_ != State::downloading) return abort(frame_index(f), frame_sub(f), abort_code::command_specifier);
    const std::uint8_t b0 = f.data[0];
    const bool t = (b0 & toggle_bit) != 0;
    if (t != toggle_) return abort(index_, sub_, abort_code::toggle_bit);
    const std::size_t n = segment_data - ((b0 >> 1) & 7);
    const std::size_t limit = size_indicated_ ? size_ : buf_.size();
    if (offset_ + n > limit || offset_ + n > buf_.size()) return abort(index_, sub_, abort_code::length_too_high);
    std::memcpy(&buf_[offset_], &f.data[1], n);
    offset_ += n;
    toggle_ = !toggle_;
    Frame r;
    r.id = cob::sdo_tx(node_);
    r.len = 8;
    r.data[0] = static_cast<std::uint8_t>((scs_download_segment << 5) | (t ? toggle_bit : 0));
    if (b0 & last_segment_bit) {
        state_ = State::idle;
        if (size_indicated_ && offset_ != size_) return abort(index_, sub_, abort_code::length_too_low);
        if (const AbortCode c = od_.write(index_, sub_, {buf_.data(), offset_}); c != abort_code::none)
            return abort(index_, sub_, c);
        ++c_.downloads;
        ++c_.segmented;
    }
    return r;
}

Frame SdoServer::initiate_upload(const Frame& f) {
    state_ = State::idle;
    const std::uint16_t index = frame_index(f);
    const std::uint8_t sub = frame_sub(f);
    if (const AbortCode c = od_.check_read(index, sub); c != abort_code::none) return abort(index, sub, c);
    const ObjectEntry& e = *od_.find(index, sub);
    if (e.size >= 1 && e.size <= expedited_data) {
        Frame r = sdo_frame(cob::sdo_tx(node_),
                            static_cast<std::uint8_t>((scs_initiate_upload << 5) | ((expedited_data - e.size) << 2) |
                                                      expedited_bit | size_bit),
                            index, sub);
        std::memcpy(&r.data[4], e.value.data(), e.size);
        ++c_.uploads;
        return r;
    }
    // Segmented (also an empty string: an expedited response cannot say "0 bytes"). The value is
    // copied now, so the segments are consistent even if the application changes it meanwhile.
    size_ = e.size;
    std::memcpy(buf_.data(), e.value.data(), size_);
    state_ = State::uploading;
    index_ = index;
    sub_ = sub;
    toggle_ = false;
    offset_ = 0;
    Frame r = sdo_frame(cob::sdo_tx(node_), static_cast<std::uint8_t>((scs_initiate_upload << 5) | size_bit), index, sub);
    put_u32(&r.data[4], static_cast<std::uint32_t>(size_));
    return r;
}

Frame SdoServer::upload_segment(const Frame& f) {
    if (state_ != State::uploading) return abort(frame_index(f), frame_sub(f), abort_code::command_specifier);
    const bool t = (f.data[0] & toggle_bit) != 0;
    if (t != toggle_) return abort(index_, sub_, abort_code::toggle_bit);
    const std::size_t n = std::min(segment_data, size_ - offset_);
    const bool last = offset_ + n == size_;
    Frame r;
    r.id = cob::sdo_tx(node_);
    r.len = 8;
    r.data[0] = static_cast<std::uint8_t>((scs_upload_segment << 5) | (t ? toggle_bit : 0) |
                                          ((segment_data - n) << 1) | (last ? last_segment_bit : 0));
    std::memcpy(&r.data[1], &buf_[offset_], n);
    offset_ += n;
    toggle_ = !toggle_;
    if (last) {
        state_ = State::idle;
        ++c_.uploads;
        ++c_.segmented;
    }
    return r;
}

}  // namespace vdc::canopen
