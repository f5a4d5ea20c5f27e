// SDO client (CiA 301, 7.2.4): expedited and segmented upload (read) and download (write) of
// one object of one server at a time. Passive: start_* returns the first request to send, each
// response handed to on_response() may give the next request (or an abort), and poll() aborts a
// transfer whose server went silent (0x05040000). The result is read when state() is done or
// aborted. No allocation: the data lives in a fixed buffer.
#pragma once
#include <array>
#include <cstdint>
#include <optional>
#include <span>

#include "vdcbus/canopen/frame.hpp"
#include "vdcbus/canopen/sdo_abort.hpp"

namespace vdc::canopen {

inline constexpr std::size_t kSdoClientMaxBytes = 1024;

enum class SdoState : std::uint8_t { idle, busy, done, aborted };
const char* to_string(SdoState s) noexcept;

class SdoClient {
public:
    explicit SdoClient(std::uint8_t node, std::int64_t timeout_ns = 100'000'000);

    // Read index:sub. Ends (aborted) any transfer in progress without sending its abort.
    Frame start_upload(std::uint16_t index, std::uint8_t sub, std::int64_t now_ns);
    // Write index:sub with `data` (at most kSdoClientMaxBytes; std::length_error beyond).
    // Expedited up to 4 bytes, segmented above.
    Frame start_download(std::uint16_t index, std::uint8_t sub, std::span<const std::uint8_t> data,
                         std::int64_t now_ns);
    // A frame from the server (COB-ID 0x580 + node; others are ignored). Returns the next
    // request, or the abort this client sends (toggle bit, unexpected command, size).
    std::optional<Frame> on_response(const Frame& f, std::int64_t now_ns);
    // The server has not answered within the timeout: aborted with 0x05040000, the abort to send.
    std::optional<Frame> poll(std::int64_t now_ns);
    // Abort the transfer in progress with `code`: the frame to send (state aborted).
    Frame abort(AbortCode code);

    SdoState state() const noexcept { return state_; }
    AbortCode abort_code() const noexcept { return abort_; }
    bool aborted_by_server() const noexcept { return by_server_; }
    std::uint16_t index() const noexcept { return index_; }
    std::uint8_t sub() const noexcept { return sub_; }
    // The uploaded bytes (done upload), or the bytes sent (download).
    std::span<const std::uint8_t> data() const noexcept { return {buf_.data(), size_}; }
    // The uploaded value as an unsigned integer (first 4 bytes, little-endian).
    std::uint32_t value() const noexcept { return get_le(data()); }
    std::uint8_t node() const noexcept { return node_; }
    void set_timeout(std::int64_t ns) noexcept { timeout_ns_ = ns; }
    std::int64_t timeout_ns() const noexcept { return timeout_ns_; }

private:
    enum class Phase : std::uint8_t { upload_initiate, upload_segment, download_initiate, download_segment };

    Frame fail(AbortCode code);  // aborted by this client
    Frame next_download_segment();
    Frame upload_segment_request() const;

    std::uint8_t node_;
    std::int64_t timeout_ns_;
    SdoState state_ = SdoState::idle;
    Phase phase_ = Phase::upload_initiate;
    std::uint16_t index_ = 0;
    std::uint8_t sub_ = 0;
    bool toggle_ = false;
    bool size_indicated_ = false;
    std::size_t size_ = 0;    // upload: bytes received (indicated_ holds the announced size); download: bytes to send
    std::size_t indicated_ = 0;
    std::size_t offset_ = 0;  // download: bytes sent
    std::int64_t last_ns_ = 0;
    AbortCode abort_ = 0;
    bool by_server_ = false;
    std::array<std::uint8_t, kSdoClientMaxBytes> buf_{};
};

}  // namespace vdc::canopen
