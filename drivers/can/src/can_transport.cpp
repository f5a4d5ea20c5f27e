#include "vdcbus/drivers/can_transport.hpp"

#include <linux/can.h>
#include <linux/can/error.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

namespace vdc::drv {

namespace {
// Valid CAN FD data lengths; a payload is padded up to the next one.
std::size_t fd_padded_length(std::size_t n) noexcept {
    static constexpr std::size_t lens[] = {12, 16, 20, 24, 32, 48, 64};
    if (n <= 8) return n;
    for (std::size_t l : lens)
        if (n <= l) return l;
    return 64;
}

[[noreturn]] void fail(int fd, const std::string& what, int err, const std::string& ifname) {
    if (fd >= 0) ::close(fd);
    if (err == EPERM || err == EACCES) throw_not_permitted("opening a CAN_RAW socket on '" + ifname + "'", err);
    if (err == ENODEV || err == ENXIO) throw_no_such_interface(ifname);
    throw_system(what + " on '" + ifname + "'", err);
}
}  // namespace

std::string describe_can_error_class(std::uint32_t c) {
    static const std::pair<std::uint32_t, const char*> names[] = {
        {CAN_ERR_TX_TIMEOUT, "tx timeout"},     {CAN_ERR_LOSTARB, "lost arbitration"},
        {CAN_ERR_CRTL, "controller problem"},   {CAN_ERR_PROT, "protocol violation"},
        {CAN_ERR_TRX, "transceiver status"},    {CAN_ERR_ACK, "no ACK on transmission"},
        {CAN_ERR_BUSOFF, "bus-off"},            {CAN_ERR_BUSERROR, "bus error"},
        {CAN_ERR_RESTARTED, "controller restarted"},
    };
    std::string s;
    for (auto& [bit, name] : names)
        if (c & bit) s += (s.empty() ? "" : ", ") + std::string(name);
    return s.empty() ? "none" : s;
}

CanTransport::CanTransport(const CanConfig& cfg) : cfg_(cfg) {
    if (cfg.interface.empty() || cfg.interface.size() >= IFNAMSIZ)
        throw TransportError(TransportError::Kind::invalid_config, EINVAL,
                             "CanConfig.interface '" + cfg.interface + "': must be 1.." +
                                 std::to_string(IFNAMSIZ - 1) + " characters (see `ip link`)");
    fd_ = ::socket(AF_CAN, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, CAN_RAW);
    if (fd_ < 0) {
        const int e = errno;
        if (e == EAFNOSUPPORT || e == EPROTONOSUPPORT)
            throw TransportError(TransportError::Kind::no_socketcan, e,
                                 "this kernel has no SocketCAN (CONFIG_CAN / CONFIG_CAN_RAW; try `modprobe can-raw`); "
                                 "run the CAN tests under User-Mode Linux (tools/uml/run-in-uml.sh)");
        fail(-1, "socket(AF_CAN)", e, cfg.interface);
    }
    ifindex_ = static_cast<int>(if_nametoindex(cfg.interface.c_str()));
    if (ifindex_ == 0) {
        ::close(fd_);
        throw_no_such_interface(cfg.interface);
    }
    ifreq ifr{};
    std::memcpy(ifr.ifr_name, cfg.interface.c_str(), cfg.interface.size());
    if (ioctl(fd_, SIOCGIFMTU, &ifr) < 0) fail(fd_, "SIOCGIFMTU", errno, cfg.interface);
    mtu_ = ifr.ifr_mtu;
    if (mtu_ != static_cast<int>(CAN_MTU) && mtu_ != static_cast<int>(CANFD_MTU)) {
        ::close(fd_);
        throw TransportError(TransportError::Kind::not_a_can_interface, EINVAL,
                             "interface '" + cfg.interface + "' is not a CAN interface (mtu " + std::to_string(mtu_) +
                                 ", CAN has 16 or 72); list CAN interfaces with `ip -details link show type can`");
    }
    if (cfg.fd && mtu_ != static_cast<int>(CANFD_MTU)) {
        ::close(fd_);
        throw TransportError(TransportError::Kind::not_fd_capable, EINVAL,
                             "CAN interface '" + cfg.interface + "' is not CAN FD-capable (mtu " + std::to_string(mtu_) +
                                 "): run `ip link set " + cfg.interface + " mtu 72` (vcan), or configure the controller "
                                 "with `ip link set " + cfg.interface + " type can bitrate B dbitrate D fd on`, "
                                 "or use classic CAN (fd = false)");
    }
    const int one = 1;
    if (cfg.fd && setsockopt(fd_, SOL_CAN_RAW, CAN_RAW_FD_FRAMES, &one, sizeof one) < 0)
        fail(fd_, "CAN_RAW_FD_FRAMES", errno, cfg.interface);
    if (!cfg.filters.empty()) {
        // The frame-format bits always take part in the match: a standard-id filter never
        // passes an extended or remote frame with the same low bits, and vice versa.
        std::vector<can_filter> kf(cfg.filters.size());
        for (std::size_t i = 0; i < kf.size(); ++i) {
            kf[i].can_id = cfg.filters[i].id & ~CAN_RTR_FLAG;
            kf[i].can_mask = cfg.filters[i].mask | CAN_EFF_FLAG | CAN_RTR_FLAG;
        }
        if (setsockopt(fd_, SOL_CAN_RAW, CAN_RAW_FILTER, kf.data(),
                       static_cast<socklen_t>(kf.size() * sizeof(can_filter))) < 0)
            fail(fd_, "CAN_RAW_FILTER (" + std::to_string(cfg.filters.size()) + " filters)", errno, cfg.interface);
    }
    const can_err_mask_t emask = cfg.error_mask & CAN_ERR_MASK;
    if (setsockopt(fd_, SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &emask, sizeof emask) < 0)
        fail(fd_, "CAN_RAW_ERR_FILTER", errno, cfg.interface);
    if (setsockopt(fd_, SOL_SOCKET, SO_RXQ_OVFL, &one, sizeof one) < 0) fail(fd_, "SO_RXQ_OVFL", errno, cfg.interface);
    if (setsockopt(fd_, SOL_SOCKET, SO_TIMESTAMPNS, &one, sizeof one) < 0)
        fail(fd_, "SO_TIMESTAMPNS", errno, cfg.interface);
    sockaddr_can addr{};
    addr.can_family = AF_CAN;
    addr.can_ifindex = ifindex_;
    if (::bind(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof addr) < 0) fail(fd_, "bind", errno, cfg.interface);
}

CanTransport::~CanTransport() {
    if (fd_ >= 0) ::close(fd_);
}

Status CanTransport::send(const Address& destination, std::span<const std::uint8_t> payload) noexcept {
    if (payload.size() > max_payload()) {
        ++c_.send_errors;
        return Status::too_large;
    }
    canfd_frame f{};
    f.can_id = destination.can_id;
    std::size_t wire;
    if (cfg_.fd) {
        f.len = static_cast<std::uint8_t>(fd_padded_length(payload.size()));
        if (cfg_.bitrate_switch) f.flags = CANFD_BRS;
        wire = CANFD_MTU;
    } else {
        f.len = static_cast<std::uint8_t>(payload.size());
        wire = CAN_MTU;
    }
    std::memcpy(f.data, payload.data(), payload.size());
    const ssize_t n = ::send(fd_, &f, wire, MSG_DONTWAIT);
    if (n < 0) {
        last_errno_ = errno;
        ++c_.send_errors;
        return status_from_errno(last_errno_);  // ENOBUFS -> tx_queue_full
    }
    ++c_.sent;
    return Status::ok;
}

CanTransport::Rx CanTransport::recv_one(std::span<std::uint8_t> buffer, Received& out) noexcept {
    // One recvmmsg() takes every queued frame (up to kBatch) in one system call; the frames are
    // handed out one per call from here, so draining a socket costs two system calls (the
    // batch, then EAGAIN), not one per frame plus one.
    if (b_.next == b_.count) {
        for (unsigned i = 0; i < kBatch; ++i) {
            b_.iov[i] = iovec{&b_.frames[i], sizeof(canfd_frame)};
            msghdr& m = b_.msgs[i].msg_hdr;
            m = msghdr{};
            m.msg_iov = &b_.iov[i];
            m.msg_iovlen = 1;
            m.msg_control = b_.ctrl[i].bytes;
            m.msg_controllen = sizeof b_.ctrl[i].bytes;
        }
        const int n = ::recvmmsg(fd_, b_.msgs.data(), kBatch, MSG_DONTWAIT, nullptr);
        if (n <= 0) {
            b_.count = b_.next = 0;
            if (n == 0 || errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR) return Rx::empty;
            last_errno_ = errno;
            return Rx::error;
        }
        b_.count = static_cast<unsigned>(n);
        b_.next = 0;
    }
    const unsigned i = b_.next++;
    return decode(b_.frames[i], b_.msgs[i].msg_hdr, b_.msgs[i].msg_len, buffer, out);
}

CanTransport::Rx CanTransport::decode(const canfd_frame& f, msghdr& msg, std::size_t n, std::span<std::uint8_t> buffer,
                                      Received& out) noexcept {
    std::int64_t rt = 0;
    for (cmsghdr* cm = CMSG_FIRSTHDR(&msg); cm; cm = CMSG_NXTHDR(&msg, cm)) {
        if (cm->cmsg_level != SOL_SOCKET) continue;
        if (cm->cmsg_type == SCM_TIMESTAMPNS) {
            timespec ts;
            std::memcpy(&ts, CMSG_DATA(cm), sizeof ts);
            rt = static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
        } else if (cm->cmsg_type == SO_RXQ_OVFL) {
            std::uint32_t drops;
            std::memcpy(&drops, CMSG_DATA(cm), sizeof drops);
            // Cumulative drop count of this socket; unsigned difference survives wrap-around.
            c_.rx_queue_overflows += static_cast<std::uint32_t>(drops - last_ovfl_);
            last_ovfl_ = drops;
        }
    }
    if (n != CAN_MTU && n != CANFD_MTU) {
        ++c_.filtered;
        return Rx::not_ours;
    }
    if (f.can_id & CAN_ERR_FLAG) {
        ++errors_.error_frames;
        errors_.last_class = f.can_id & CAN_ERR_MASK;
        std::memcpy(errors_.last_data.data(), f.data, 8);
        errors_.last_realtime_ns = rt;
        return Rx::not_ours;
    }
    if (f.can_id & CAN_RTR_FLAG) {  // remote frames carry no data; the protocol does not use them
        ++c_.filtered;
        return Rx::not_ours;
    }
    const std::size_t len = f.len > CANFD_MAX_DLEN ? CANFD_MAX_DLEN : f.len;
    out.wire_length = len;
    out.length = len < buffer.size() ? len : buffer.size();
    std::memcpy(buffer.data(), f.data, out.length);
    out.source = Address{{}, f.can_id};
    out.destination = out.source;
    out.kernel_realtime_ns = rt;
    out.kernel_monotonic_ns = rt ? realtime_to_monotonic(rt) : rt::now_ns();
    return Rx::frame;
}

Status CanTransport::receive(std::span<std::uint8_t> buffer, MonoNs deadline, Received& out) noexcept {
    return receive_until(fd_, wait_mode_, deadline, out, c_, last_errno_, [&] { return recv_one(buffer, out); });
}

Status CanTransport::try_receive(std::span<std::uint8_t> buffer, Received& out) noexcept {
    return receive_queued(out, c_, last_errno_, [&] { return recv_one(buffer, out); });
}

std::size_t CanTransport::drain() noexcept {
    std::size_t n = b_.count - b_.next;
    b_.count = b_.next = 0;
    canfd_frame f;
    while (::recv(fd_, &f, sizeof f, MSG_DONTWAIT) >= 0) ++n;
    c_.drained += n;
    return n;
}

}  // namespace vdc::drv
