#include "vdcbus/canopen/sdo_client.hpp"

#include <algorithm>
#include <cstring>
#include <stdexcept>
#include <string>

#include "vdcbus/canopen/cob_id.hpp"
#include "vdcbus/canopen/sdo_protocol.hpp"

namespace vdc::canopen {

using namespace sdo;

const char* to_string(SdoState s) noexcept {
    switch (s) {
        case SdoState::idle: return "idle";
        case SdoState::busy: return "busy";
        case SdoState::done: return "done";
        case SdoState::aborted: return "aborted";
    }
    return "?";
}

SdoClient::SdoClient(std::uint8_t node, std::int64_t timeout_ns) : node_(node), timeout_ns_(timeout_ns) {}

Frame SdoClient::fail(AbortCode code) {
    state_ = SdoState::aborted;
    abort_ = code;
    by_server_ = false;
    return abort_frame(cob::sdo_rx(node_), index_, sub_, code);
}

Frame SdoClient::abort(AbortCode code) { return fail(code); }

Frame SdoClient::start_upload(std::uint16_t index, std::uint8_t sub, std::int64_t now_ns) {
    state_ = SdoState::busy;
    phase_ = Phase::upload_initiate;
    index_ = index;
    sub_ = sub;
    size_ = indicated_ = offset_ = 0;
    abort_ = 0;
    by_server_ = false;
    last_ns_ = now_ns;
    return sdo_frame(cob::sdo_rx(node_), ccs_initiate_upload << 5, index, sub);
}

Frame SdoClient::start_download(std::uint16_t index, std::uint8_t sub, std::span<const std::uint8_t> data,
                                std::int64_t now_ns) {
    if (data.size() > buf_.size())
        throw std::length_error("SDO download of " + std::to_string(data.size()) + " bytes: at most " +
                                std::to_string(buf_.size()));
    state_ = SdoState::busy;
    phase_ = Phase::download_initiate;
    index_ = index;
    sub_ = sub;
    std::memcpy(buf_.data(), data.data(), data.size());
    size_ = data.size();
    offset_ = 0;
    abort_ = 0;
    by_server_ = false;
    last_ns_ = now_ns;
    if (size_ >= 1 && size_ <= expedited_data) {
        Frame f = sdo_frame(cob::sdo_rx(node_),
                            static_cast<std::uint8_t>((ccs_initiate_download << 5) | ((expedited_data - size_) << 2) |
                                                      expedited_bit | size_bit),
                            index, sub);
        std::memcpy(&f.data[4], buf_.data(), size_);
        return f;
    }
    Frame f = sdo_frame(cob::sdo_rx(node_), static_cast<std::uint8_t>((ccs_initiate_download << 5) | size_bit), index, sub);
    put_u32(&f.data[4], static_cast<std::uint32_t>(size_));
    return f;
}

Frame SdoClient::next_download_segment() {
    const std::size_t n = std::min(segment_data, size_ - offset_);
    const bool last = offset_ + n == size_;
    Frame f;
    f.id = cob::sdo_rx(node_);
    f.len = 8;
    f.data[0] = static_cast<std::uint8_t>((ccs_download_segment << 5) | (toggle_ ? toggle_bit : 0) |
                                          ((segment_data - n) << 1) | (last ? last_segment_bit : 0));
    std::memcpy(&f.data[1], &buf_[offset_], n);
    offset_ += n;
    return f;
}

Frame SdoClient::upload_segment_request() const {
    Frame f;
    f.id = cob::sdo_rx(node_);
    f.len = 8;
    f.data[0] = static_cast<std::uint8_t>((ccs_upload_segment << 5) | (toggle_ ? toggle_bit : 0));
    return f;
}

std::optional<Frame> SdoClient::on_response(const Frame& in, std::int64_t now_ns) {
    if (in.id != cob::sdo_tx(node_) || state_ != SdoState::busy || in.len == 0) return std::nullopt;
    Frame f = in;
    for (std::size_t i = f.len; i < kFrameData; ++i) f.data[i] = 0;
    last_ns_ = now_ns;
    const std::uint8_t cs = command_specifier(f);
    const std::uint8_t b0 = f.data[0];
    if (cs == cs_abort) {
        state_ = SdoState::aborted;
        abort_ = get_u32(&f.data[4]);
        by_server_ = true;
        return std::nullopt;
    }
    const bool initiate = phase_ == Phase::upload_initiate || phase_ == Phase::download_initiate;
    if (initiate && (frame_index(f) != index_ || frame_sub(f) != sub_)) return fail(abort_code::general);
    switch (phase_) {
        case Phase::upload_initiate: {
            if (cs != scs_initiate_upload) return fail(abort_code::command_specifier);
            if (b0 & expedited_bit) {
                size_ = (b0 & size_bit) ? expedited_data - ((b0 >> 2) & 3) : expedited_data;
                std::memcpy(buf_.data(), &f.data[4], size_);
                state_ = SdoState::done;
                return std::nullopt;
            }
            size_indicated_ = (b0 & size_bit) != 0;
            indicated_ = size_indicated_ ? get_u32(&f.data[4]) : 0;
            if (indicated_ > buf_.size()) return fail(abort_code::out_of_memory);
            size_ = 0;
            toggle_ = false;
            phase_ = Phase::upload_segment;
            return upload_segment_request();
        }
        case Phase::upload_segment: {
            if (cs != scs_upload_segment) return fail(abort_code::command_specifier);
            if (((b0 & toggle_bit) != 0) != toggle_) return fail(abort_code::toggle_bit);
            const std::size_t n = segment_data - ((b0 >> 1) & 7);
            if (size_ + n > buf_.size()) return fail(abort_code::out_of_memory);
            if (size_indicated_ && size_ + n > indicated_) return fail(abort_code::length_mismatch);
            std::memcpy(&buf_[size_], &f.data[1], n);
            size_ += n;
            if (b0 & last_segment_bit) {
                if (size_indicated_ && size_ != indicated_) return fail(abort_code::length_mismatch);
                state_ = SdoState::done;
                return std::nullopt;
            }
            toggle_ = !toggle_;
            return upload_segment_request();
        }
        case Phase::download_initiate: {
            if (cs != scs_initiate_download) return fail(abort_code::command_specifier);
            if (size_ >= 1 && size_ <= expedited_data) {
                state_ = SdoState::done;
                return std::nullopt;
            }
            toggle_ = false;
            phase_ = Phase::download_segment;
            return next_download_segment();
        }
        case Phase::download_segment: {
            if (cs != scs_download_segment) return fail(abort_code::command_specifier);
            if (((b0 & toggle_bit) != 0) != toggle_) return fail(abort_code::toggle_bit);
            if (offset_ == size_) {
                state_ = SdoState::done;
                return std::nullopt;
            }
            toggle_ = !toggle_;
            return next_download_segment();
        }
    }
    return std::nullopt;
}

std::optional<Frame> SdoClient::poll(std::int64_t now_ns) {
    if (state_ != SdoState::busy || now_ns - last_ns_ < timeout_ns_) return std::nullopt;
    return fail(abort_code::timeout);
}

}  // namespace vdc::canopen
