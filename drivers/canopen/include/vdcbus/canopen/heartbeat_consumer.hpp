// Heartbeat consumer (CiA 301, 7.2.8.3.2.2): watches one node's heartbeat. Armed with start(),
// it counts a timeout from then until the first heartbeat, and from each heartbeat to the next.
// A boot-up message after start() means the node reset itself (its PDO configuration is gone).
#pragma once
#include <cstdint>

#include "vdcbus/canopen/frame.hpp"
#include "vdcbus/canopen/nmt.hpp"

namespace vdc::canopen {

class HeartbeatConsumer {
public:
    HeartbeatConsumer(std::uint8_t node, std::int64_t timeout_ns) : node_(node), timeout_ns_(timeout_ns) {}

    void start(std::int64_t now_ns) noexcept;
    void stop() noexcept { armed_ = false; }
    // True if `f` is this node's boot-up or heartbeat message (then recorded).
    bool on_frame(const Frame& f, std::int64_t now_ns) noexcept;
    // Armed and no heartbeat for longer than the timeout (0 = never times out).
    bool timed_out(std::int64_t now_ns) const noexcept;

    NmtState state() const noexcept { return state_; }
    std::int64_t last_ns() const noexcept { return last_ns_; }
    std::uint64_t count() const noexcept { return count_; }
    std::uint64_t boot_ups() const noexcept { return boot_ups_; }  // since start()
    std::int64_t timeout_ns() const noexcept { return timeout_ns_; }
    bool armed() const noexcept { return armed_; }

private:
    std::uint8_t node_;
    std::int64_t timeout_ns_;
    bool armed_ = false;
    NmtState state_ = NmtState::boot_up;
    std::int64_t last_ns_ = 0;
    std::uint64_t count_ = 0;
    std::uint64_t boot_ups_ = 0;
};

}  // namespace vdc::canopen
