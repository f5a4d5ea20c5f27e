// SDO server (CiA 301, 7.2.4): expedited and segmented upload and download over an object
// dictionary. Passive: the device hands in each request frame (COB-ID 0x600 + node) and the
// time, and sends the frame it gets back (COB-ID 0x580 + node). poll() ends a segmented transfer
// whose client went silent. Block transfer is not supported (answered with an abort).
#pragma once
#include <array>
#include <cstdint>
#include <optional>

#include "vdcbus/canopen/frame.hpp"
#include "vdcbus/canopen/object_dictionary.hpp"

namespace vdc::canopen {

struct SdoServerCounters {
    std::uint64_t requests = 0;
    std::uint64_t uploads = 0;    // completed, expedited or segmented
    std::uint64_t downloads = 0;  // completed
    std::uint64_t segmented = 0;  // completed segmented transfers (either way)
    std::uint64_t aborts_sent = 0;
    std::uint64_t aborts_received = 0;
    std::uint64_t timeouts = 0;
    AbortCode last_abort = 0;     // last code sent or received
};

class SdoServer {
public:
    SdoServer(ObjectDictionary& od, std::uint8_t node, std::int64_t timeout_ns = 1'000'000'000);

    // One request; returns the response (none after the client's own abort). Frames on other
    // COB-IDs are ignored.
    std::optional<Frame> on_request(const Frame& request, std::int64_t now_ns);
    // A segmented transfer that has waited longer than the timeout for its next segment: the
    // abort (0x05040000) to send; the server is idle again.
    std::optional<Frame> poll(std::int64_t now_ns);
    // When poll() would abort the transfer in progress (INT64_MAX when idle).
    std::int64_t deadline_ns() const noexcept { return state_ == State::idle ? INT64_MAX : last_ns_ + timeout_ns_; }

    bool busy() const noexcept { return state_ != State::idle; }
    const SdoServerCounters& counters() const noexcept { return c_; }
    void set_node(std::uint8_t node) noexcept { node_ = node; }

private:
    enum class State : std::uint8_t { idle, uploading, downloading };

    Frame abort(std::uint16_t index, std::uint8_t sub, AbortCode code);
    Frame initiate_download(const Frame& f);
    Frame download_segment(const Frame& f);
    Frame initiate_upload(const Frame& f);
    Frame upload_segment(const Frame& f);

    ObjectDictionary& od_;
    std::uint8_t node_;
    std::int64_t timeout_ns_;
    State state_ = State::idle;
    std::uint16_t index_ = 0;
    std::uint8_t sub_ = 0;
    bool toggle_ = false;
    bool size_indicated_ = false;
    std::size_t size_ = 0;    // bytes of the transfer (upload: the value; download: as indicated)
    std::size_t offset_ = 0;  // bytes transferred so far
    std::int64_t last_ns_ = 0;
    std::array<std::uint8_t, kMaxObjectBytes> buf_{};
    SdoServerCounters c_;
};

}  // namespace vdc::canopen
