#include "vdcbus/drivers/eth_transport.hpp"

#include <arpa/inet.h>
#include <linux/if_packet.h>
#include <net/ethernet.h>
#include <net/if.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>

namespace vdc::drv {

namespace {
constexpr std::size_t kHeader = 14;  // dst(6) src(6) EtherType(2); VLAN tags arrive stripped

[[noreturn]] void fail(int fd, const std::string& what, int err, const std::string& ifname) {
    if (fd >= 0) ::close(fd);
    if (err == EPERM || err == EACCES) throw_not_permitted("opening a raw packet socket on '" + ifname + "'", err);
    if (err == ENODEV || err == ENXIO) throw_no_such_interface(ifname);
    throw_system(what + " on '" + ifname + "'", err);
}
}  // namespace

EthTransport::EthTransport(const EthConfig& cfg) : cfg_(cfg), ethertype_be_(htons(cfg.ethertype)) {
    if (cfg.interface.empty() || cfg.interface.size() >= IFNAMSIZ)
        throw TransportError(TransportError::Kind::invalid_config, EINVAL,
                             "EthConfig.interface '" + cfg.interface + "': must be 1.." +
                                 std::to_string(IFNAMSIZ - 1) + " characters (see `ip link`)");
    if (cfg.ethertype < 0x0600)
        throw TransportError(TransportError::Kind::invalid_config, EINVAL,
                             "EthConfig.ethertype " + std::to_string(cfg.ethertype) +
                                 ": must be an EtherType >= 0x0600 (default 0x88B5)");
    if (cfg.group && !is_group(*cfg.group))
        throw TransportError(TransportError::Kind::invalid_config, EINVAL,
                             "EthConfig.group " + to_string(*cfg.group) +
                                 ": not a multicast address (first octet must be odd, e.g. 01:...)");

    ifindex_ = static_cast<int>(if_nametoindex(cfg.interface.c_str()));
    if (ifindex_ == 0) throw_no_such_interface(cfg.interface);

    fd_ = ::socket(AF_PACKET, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, ethertype_be_);
    if (fd_ < 0) fail(-1, "socket(AF_PACKET)", errno, cfg.interface);

    ifreq ifr{};
    std::memcpy(ifr.ifr_name, cfg.interface.c_str(), cfg.interface.size());
    if (ioctl(fd_, SIOCGIFHWADDR, &ifr) < 0) fail(fd_, "SIOCGIFHWADDR", errno, cfg.interface);
    if (ifr.ifr_hwaddr.sa_family != 1 /* ARPHRD_ETHER */) {
        ::close(fd_);
        throw TransportError(TransportError::Kind::invalid_config, EINVAL,
                             "interface '" + cfg.interface + "' is not an Ethernet interface (hardware type " +
                                 std::to_string(ifr.ifr_hwaddr.sa_family) + "); pick one from `ip link`");
    }
    std::memcpy(mac_.data(), ifr.ifr_hwaddr.sa_data, 6);
    if (ioctl(fd_, SIOCGIFMTU, &ifr) < 0) fail(fd_, "SIOCGIFMTU", errno, cfg.interface);
    mtu_ = ifr.ifr_mtu;
    if (cfg.min_mtu > 0 && static_cast<std::size_t>(mtu_) < cfg.min_mtu) {
        ::close(fd_);
        throw TransportError(TransportError::Kind::mtu_too_small, EMSGSIZE,
                             "interface '" + cfg.interface + "' has MTU " + std::to_string(mtu_) +
                                 " but the bus needs MTU >= " + std::to_string(cfg.min_mtu) +
                                 ": run `ip link set " + cfg.interface + " mtu " + std::to_string(cfg.min_mtu) + "`");
    }

    sockaddr_ll sll{};
    sll.sll_family = AF_PACKET;
    sll.sll_protocol = ethertype_be_;
    sll.sll_ifindex = ifindex_;
    if (::bind(fd_, reinterpret_cast<sockaddr*>(&sll), sizeof sll) < 0) fail(fd_, "bind", errno, cfg.interface);

    if (cfg.group) {
        packet_mreq mr{};
        mr.mr_ifindex = ifindex_;
        mr.mr_type = PACKET_MR_MULTICAST;
        mr.mr_alen = 6;
        std::memcpy(mr.mr_address, cfg.group->data(), 6);
        if (setsockopt(fd_, SOL_PACKET, PACKET_ADD_MEMBERSHIP, &mr, sizeof mr) < 0)
            fail(fd_, "PACKET_ADD_MEMBERSHIP " + to_string(*cfg.group), errno, cfg.interface);
    }
    const int one = 1;
    if (cfg.qdisc_bypass && setsockopt(fd_, SOL_PACKET, PACKET_QDISC_BYPASS, &one, sizeof one) < 0)
        fail(fd_, "PACKET_QDISC_BYPASS", errno, cfg.interface);
    if (cfg.kernel_timestamps && setsockopt(fd_, SOL_SOCKET, SO_TIMESTAMPNS, &one, sizeof one) < 0)
        fail(fd_, "SO_TIMESTAMPNS", errno, cfg.interface);
    if (cfg.busy_poll_us > 0 &&
        setsockopt(fd_, SOL_SOCKET, SO_BUSY_POLL, &cfg.busy_poll_us, sizeof cfg.busy_poll_us) < 0) {
        const int e = errno;
        if (e == EPERM) {
            ::close(fd_);
            throw TransportError(TransportError::Kind::not_permitted, e,
                                 "SO_BUSY_POLL " + std::to_string(cfg.busy_poll_us) + " us on '" + cfg.interface +
                                     "' needs CAP_NET_ADMIN: run as root, `sudo setcap cap_net_raw,cap_net_admin+ep "
                                     "BINARY`, or set busy_poll_us = 0");
        }
        fail(fd_, "SO_BUSY_POLL", e, cfg.interface);
    }
    if (cfg.rcvbuf_bytes > 0 &&
        setsockopt(fd_, SOL_SOCKET, SO_RCVBUF, &cfg.rcvbuf_bytes, sizeof cfg.rcvbuf_bytes) < 0)
        fail(fd_, "SO_RCVBUF", errno, cfg.interface);
    if (cfg.rx_ring_frames > 0) {
        if (const int e = ring_.attach(fd_, cfg.rx_ring_frames, mtu_); e != 0)
            fail(fd_, "PACKET_RX_RING of " + std::to_string(cfg.rx_ring_frames) + " frames", e, cfg.interface);
    }
    // Start the drop counter from zero: reading PACKET_STATISTICS resets it.
    tpacket_stats st{};
    socklen_t len = sizeof st;
    getsockopt(fd_, SOL_PACKET, PACKET_STATISTICS, &st, &len);
}

EthTransport::~EthTransport() {
    if (fd_ >= 0) ::close(fd_);
}

bool EthTransport::is_ours(const std::uint8_t* dst) const noexcept {
    if (std::memcmp(dst, mac_.data(), 6) == 0) return true;
    if (std::memcmp(dst, kBroadcastMac.data(), 6) == 0) return true;
    return cfg_.group && std::memcmp(dst, cfg_.group->data(), 6) == 0;
}

Status EthTransport::send(const Address& destination, std::span<const std::uint8_t> payload) noexcept {
    if (payload.size() > static_cast<std::size_t>(mtu_)) {
        ++c_.send_errors;
        return Status::too_large;
    }
    std::uint8_t hdr[kHeader];
    std::memcpy(hdr, destination.mac.data(), 6);
    std::memcpy(hdr + 6, mac_.data(), 6);
    std::memcpy(hdr + 12, &ethertype_be_, 2);
    iovec iov[2] = {{hdr, kHeader}, {const_cast<std::uint8_t*>(payload.data()), payload.size()}};
    msghdr msg{};
    msg.msg_iov = iov;
    msg.msg_iovlen = payload.empty() ? 1 : 2;
    const ssize_t n = ::sendmsg(fd_, &msg, MSG_DONTWAIT);
    if (n < 0) {
        last_errno_ = errno;
        ++c_.send_errors;
        return status_from_errno(last_errno_);
    }
    ++c_.sent;
    just_sent_ = true;
    return Status::ok;
}

EthTransport::Rx EthTransport::recv_one(std::span<std::uint8_t> buffer, Received& out) noexcept {
    std::uint8_t hdr[kHeader];
    iovec iov[2] = {{hdr, kHeader}, {buffer.data(), buffer.size()}};
    alignas(cmsghdr) char ctrl[CMSG_SPACE(sizeof(timespec))];
    msghdr msg{};
    msg.msg_iov = iov;
    msg.msg_iovlen = 2;
    if (cfg_.kernel_timestamps) {
        msg.msg_control = ctrl;
        msg.msg_controllen = sizeof ctrl;
    }
    // MSG_TRUNC: packet sockets then return the frame's real length even if it did not fit.
    const ssize_t n = ::recvmsg(fd_, &msg, MSG_DONTWAIT | MSG_TRUNC);
    if (n < 0) {
        if (errno == EAGAIN || errno == EWOULDBLOCK) return Rx::empty;
        if (errno == EINTR) return Rx::empty;
        last_errno_ = errno;
        return Rx::error;
    }
    // The socket is bound to our EtherType, so the kernel hands us only those (a protocol-bound
    // packet socket never sees our own transmits); frames to other hosts (bridge floods,
    // promiscuous NIC) and to other groups still arrive and are dropped here by destination.
    if (static_cast<std::size_t>(n) < kHeader || std::memcmp(hdr + 12, &ethertype_be_, 2) != 0 || !is_ours(hdr)) {
        ++c_.filtered;
        return Rx::not_ours;
    }
    const std::size_t wire = static_cast<std::size_t>(n) - kHeader;
    out.wire_length = wire;
    out.length = wire < buffer.size() ? wire : buffer.size();
    std::memcpy(out.destination.mac.data(), hdr, 6);
    std::memcpy(out.source.mac.data(), hdr + 6, 6);
    out.destination.can_id = out.source.can_id = 0;
    out.kernel_realtime_ns = 0;
    for (cmsghdr* cm = msg.msg_controllen ? CMSG_FIRSTHDR(&msg) : nullptr; cm; cm = CMSG_NXTHDR(&msg, cm)) {
        if (cm->cmsg_level == SOL_SOCKET && cm->cmsg_type == SCM_TIMESTAMPNS) {
            timespec ts;
            std::memcpy(&ts, CMSG_DATA(cm), sizeof ts);
            out.kernel_realtime_ns = static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
        }
    }
    out.kernel_monotonic_ns = out.kernel_realtime_ns ? realtime_to_monotonic(out.kernel_realtime_ns) : rt::now_ns();
    return Rx::frame;
}

EthTransport::Rx EthTransport::ring_one(std::span<std::uint8_t> buffer, Received& out) noexcept {
    RingFrame f;
    if (!ring_.peek(f)) return Rx::empty;
    // Same checks as recv_one: our EtherType (the bind guarantees it, but the ring is cheap to
    // check) and a destination that is ours.
    if (f.captured < kHeader || std::memcmp(f.mac + 12, &ethertype_be_, 2) != 0 || !is_ours(f.mac)) {
        ring_.release();
        ++c_.filtered;
        return Rx::not_ours;
    }
    const std::size_t wire = f.wire - kHeader;
    const std::size_t have = f.captured - kHeader;
    out.wire_length = wire;
    out.length = std::min(have, buffer.size());
    std::memcpy(out.destination.mac.data(), f.mac, 6);
    std::memcpy(out.source.mac.data(), f.mac + 6, 6);
    out.destination.can_id = out.source.can_id = 0;
    std::memcpy(buffer.data(), f.mac + kHeader, out.length);
    out.kernel_realtime_ns = f.realtime_ns;
    out.kernel_monotonic_ns = realtime_to_monotonic(f.realtime_ns);
    ring_.release();
    return Rx::frame;
}

Status EthTransport::receive(std::span<std::uint8_t> buffer, MonoNs deadline, Received& out) noexcept {
    // Right after a send the reply cannot be queued yet: wait first and save the recvmsg that
    // would fail with EAGAIN. Otherwise (burst of replies) read first: frames are likely queued.
    // A spinning receiver never sleeps, so it always reads first.
    if (wait_mode_ == WaitMode::sleep && (just_sent_ || !cfg_.read_first)) {
        just_sent_ = false;
        const int w = wait_readable(fd_, deadline);
        if (w == 0) {
            // The deadline may have passed with the frame already queued; one look costs little.
            if (take_one(buffer, out) == Rx::frame) return count_received(out, c_);
            ++c_.timed_out;
            return Status::timed_out;
        }
        if (w < 0) {
            last_errno_ = -w;
            return status_from_errno(last_errno_);
        }
    }
    return receive_until(fd_, wait_mode_, deadline, out, c_, last_errno_, [&] { return take_one(buffer, out); });
}

Status EthTransport::try_receive(std::span<std::uint8_t> buffer, Received& out) noexcept {
    return receive_queued(out, c_, last_errno_, [&] { return take_one(buffer, out); });
}

std::size_t EthTransport::drain() noexcept {
    std::size_t n = 0;
    std::uint8_t sink[64];
    for (RingFrame f; ring_.attached() && ring_.peek(f);) {
        ring_.release();
        ++n;
    }
    for (;;) {
        const ssize_t r = ::recv(fd_, sink, sizeof sink, MSG_DONTWAIT | MSG_TRUNC);
        if (r < 0) break;
        ++n;
    }
    c_.drained += n;
    return n;
}

Counters EthTransport::counters() noexcept {
    // PACKET_STATISTICS returns the drops since the last read and resets them: accumulate.
    tpacket_stats st{};
    socklen_t len = sizeof st;
    if (getsockopt(fd_, SOL_PACKET, PACKET_STATISTICS, &st, &len) == 0) c_.rx_queue_overflows += st.tp_drops;
    return c_;
}

}  // namespace vdc::drv
