#include "vdcbus/canopen/heartbeat_consumer.hpp"

#include "vdcbus/canopen/cob_id.hpp"

namespace vdc::canopen {

void HeartbeatConsumer::start(std::int64_t now_ns) noexcept {
    armed_ = true;
    last_ns_ = now_ns;
    boot_ups_ = 0;
}

bool HeartbeatConsumer::on_frame(const Frame& f, std::int64_t now_ns) noexcept {
    if (f.id != cob::heartbeat(node_)) return false;
    const auto s = parse_heartbeat(f);
    if (!s) return false;
    state_ = *s;
    last_ns_ = now_ns;
    ++count_;
    if (*s == NmtState::boot_up && armed_) ++boot_ups_;
    return true;
}

bool HeartbeatConsumer::timed_out(std::int64_t now_ns) const noexcept {
    return armed_ && timeout_ns_ > 0 && now_ns - last_ns_ > timeout_ns_;
}

}  // namespace vdc::canopen
