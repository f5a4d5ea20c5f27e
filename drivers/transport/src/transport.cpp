#include "vdcbus/drivers/transport.hpp"

#include <poll.h>
#include <time.h>

#include <cerrno>
#include <cstdio>

namespace vdc::drv {

MonoNs realtime_to_monotonic(std::int64_t realtime_ns) noexcept {
    timespec rt{}, mono{};
    clock_gettime(CLOCK_REALTIME, &rt);
    clock_gettime(CLOCK_MONOTONIC, &mono);
    const std::int64_t offset = (static_cast<std::int64_t>(rt.tv_sec) - mono.tv_sec) * 1'000'000'000 +
                                (rt.tv_nsec - mono.tv_nsec);
    return realtime_ns - offset;
}

std::string to_string(const MacAddress& m) {
    char buf[18];
    std::snprintf(buf, sizeof buf, "%02x:%02x:%02x:%02x:%02x:%02x", m[0], m[1], m[2], m[3], m[4], m[5]);
    return buf;
}

std::string to_string(const Address& a) {
    if (a.mac != MacAddress{}) return to_string(a.mac);
    if (a.can_id == kCanMasterStation) return "CAN master";
    if (a.can_id == 0x7F) return "CAN all nodes";
    return "CAN node " + std::to_string(a.can_id);
}

const char* to_string(Status s) noexcept {
    switch (s) {
        case Status::ok: return "ok";
        case Status::timed_out: return "timed out";
        case Status::truncated: return "truncated (frame larger than the receive buffer)";
        case Status::too_large: return "payload larger than the transport's max_payload()";
        case Status::tx_queue_full: return "transmit queue full (ENOBUFS)";
        case Status::link_down: return "link down or interface gone";
        case Status::io_error: return "I/O error (see last_errno())";
    }
    return "unknown status";
}

Status status_from_errno(int err) noexcept {
    switch (err) {
        case ENOBUFS:
        case EAGAIN: return Status::tx_queue_full;
        case ENETDOWN:
        case ENXIO:
        case ENODEV: return Status::link_down;
        case EMSGSIZE: return Status::too_large;
        default: return Status::io_error;
    }
}

int wait_readable(int fd, MonoNs deadline) noexcept {
    for (;;) {
        const MonoNs left = deadline - rt::now_ns();
        if (left <= 0) return 0;
        timespec ts{static_cast<time_t>(left / 1'000'000'000), static_cast<long>(left % 1'000'000'000)};
        pollfd p{fd, POLLIN, 0};
        const int r = ppoll(&p, 1, &ts, nullptr);
        if (r > 0) {
            if (p.revents & (POLLERR | POLLNVAL)) return (p.revents & POLLNVAL) ? -EBADF : 1;
            return 1;
        }
        if (r == 0) {
            // ppoll rounds to the timer slack; loop so we never report a timeout early.
            continue;
        }
        if (errno != EINTR) return -errno;
    }
}

void throw_no_such_interface(const std::string& ifname) {
    throw TransportError(TransportError::Kind::no_such_interface, ENODEV,
                         "no network interface named '" + ifname +
                             "': list the interfaces with `ip link` and pass one of those names");
}

void throw_not_permitted(const std::string& what, int err) {
    throw TransportError(TransportError::Kind::not_permitted, err,
                         what + ": not permitted (needs CAP_NET_RAW): run as root or give the binary the "
                                "capability with `sudo setcap cap_net_raw,cap_net_admin+ep BINARY`");
}

void throw_system(const std::string& what, int err) {
    throw TransportError(TransportError::Kind::system, err,
                         what + ": " + std::generic_category().message(err));
}

}  // namespace vdc::drv
