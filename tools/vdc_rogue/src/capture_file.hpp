// Frames on disk, as pcap (Ethernet link type): the rogue's --record of what it saw, and the
// frames an earlier run left (its --record, or `tcpdump -w` of the bridge) for --replay.
#pragma once
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

namespace vdc::rogue {

class CaptureWriter {
public:
    // Throws std::runtime_error naming the file.
    explicit CaptureWriter(const std::string& path);
    ~CaptureWriter();
    CaptureWriter(const CaptureWriter&) = delete;
    CaptureWriter& operator=(const CaptureWriter&) = delete;
    void write(std::span<const std::uint8_t> frame, std::int64_t realtime_ns);
    void flush();
    std::uint64_t frames() const noexcept { return frames_; }

private:
    struct Handles;
    std::unique_ptr<Handles> h_;
    std::uint64_t frames_ = 0;
};

// Every frame of an Ethernet pcap file, in order. Throws std::runtime_error naming the file
// (cannot be opened, not Ethernet).
std::vector<std::vector<std::uint8_t>> read_capture(const std::string& path);

}  // namespace vdc::rogue
