#include "packet_socket.hpp"

#include <arpa/inet.h>
#include <linux/if_packet.h>
#include <net/ethernet.h>
#include <net/if.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cstring>
#include <ctime>

namespace vdc::rogue {
namespace {

[[noreturn]] void fail(const std::string& what) { throw SocketError(what + ": " + std::strerror(errno)); }

}  // namespace

PacketSocket::PacketSocket(const std::string& interface, std::uint16_t ethertype, Mode mode) {
    if (interface.empty() || interface.size() >= IFNAMSIZ) throw SocketError("--interface '" + interface + "': not a link name");
    const bool listen = mode == Mode::listen;
    // Protocol 0: the kernel hands this socket no frame at all.
    const std::uint16_t proto = listen ? htons(ethertype) : 0;
    fd_ = ::socket(AF_PACKET, SOCK_RAW | SOCK_CLOEXEC, proto);
    if (fd_ < 0) fail("socket(AF_PACKET) on " + interface + " (needs CAP_NET_RAW)");
    ifreq ifr{};
    std::strncpy(ifr.ifr_name, interface.c_str(), IFNAMSIZ - 1);
    if (::ioctl(fd_, SIOCGIFINDEX, &ifr) < 0) {
        const int e = errno;
        ::close(fd_);
        errno = e;
        fail("interface " + interface);
    }
    ifindex_ = ifr.ifr_ifindex;
    if (::ioctl(fd_, SIOCGIFHWADDR, &ifr) < 0) fail("SIOCGIFHWADDR " + interface);
    std::memcpy(mac_.data(), ifr.ifr_hwaddr.sa_data, 6);
    sockaddr_ll sll{};
    sll.sll_family = AF_PACKET;
    sll.sll_protocol = proto;
    sll.sll_ifindex = ifindex_;
    if (::bind(fd_, reinterpret_cast<sockaddr*>(&sll), sizeof sll) < 0) fail("bind " + interface);
    if (!listen) return;
    // Our own sends (a flood's too, from its socket) are not looked at: not even copied to us.
    const int ignore = 1;
    if (::setsockopt(fd_, SOL_PACKET, PACKET_IGNORE_OUTGOING, &ignore, sizeof ignore) < 0)
        fail("PACKET_IGNORE_OUTGOING " + interface);
    // Promiscuous: a listener takes every frame the port gets, whoever it is for.
    packet_mreq mr{};
    mr.mr_ifindex = ifindex_;
    mr.mr_type = PACKET_MR_PROMISC;
    if (::setsockopt(fd_, SOL_PACKET, PACKET_ADD_MEMBERSHIP, &mr, sizeof mr) < 0) fail("PACKET_MR_PROMISC " + interface);
    const int on = 1;
    if (::setsockopt(fd_, SOL_SOCKET, SO_TIMESTAMPNS, &on, sizeof on) < 0) fail("SO_TIMESTAMPNS " + interface);
}

PacketSocket::~PacketSocket() {
    if (fd_ >= 0) ::close(fd_);
}

long PacketSocket::receive(std::span<std::uint8_t> buffer, int timeout_us, std::int64_t* arrival_ns) noexcept {
    for (;;) {
        pollfd p{fd_, POLLIN, 0};
        timespec ts{timeout_us / 1'000'000, static_cast<long>(timeout_us % 1'000'000) * 1000};
        const int r = ::ppoll(&p, 1, &ts, nullptr);
        if (r == 0) return 0;
        if (r < 0) return errno == EINTR ? 0 : -1;
        sockaddr_ll from{};
        iovec iov{buffer.data(), buffer.size()};
        alignas(cmsghdr) char control[CMSG_SPACE(sizeof(timespec))];
        msghdr msg{};
        msg.msg_name = &from;
        msg.msg_namelen = sizeof from;
        msg.msg_iov = &iov;
        msg.msg_iovlen = 1;
        msg.msg_control = control;
        msg.msg_controllen = sizeof control;
        const ssize_t n = ::recvmsg(fd_, &msg, MSG_DONTWAIT | MSG_TRUNC);
        if (n < 0) {
            if (errno == EAGAIN || errno == EINTR) continue;
            return -1;
        }
        if (from.sll_pkttype == PACKET_OUTGOING) continue;  // our own send
        *arrival_ns = 0;
        for (cmsghdr* c = CMSG_FIRSTHDR(&msg); c != nullptr; c = CMSG_NXTHDR(&msg, c))
            if (c->cmsg_level == SOL_SOCKET && c->cmsg_type == SCM_TIMESTAMPNS) {
                timespec t{};
                std::memcpy(&t, CMSG_DATA(c), sizeof t);
                *arrival_ns = std::int64_t{t.tv_sec} * 1'000'000'000 + t.tv_nsec;
            }
        if (*arrival_ns == 0) {
            timespec t{};
            ::clock_gettime(CLOCK_REALTIME, &t);
            *arrival_ns = std::int64_t{t.tv_sec} * 1'000'000'000 + t.tv_nsec;
        }
        return static_cast<std::size_t>(n) > buffer.size() ? static_cast<long>(buffer.size()) : static_cast<long>(n);
    }
}

bool PacketSocket::send(std::span<const std::uint8_t> frame) noexcept {
    sockaddr_ll to{};
    to.sll_family = AF_PACKET;
    to.sll_ifindex = ifindex_;
    to.sll_halen = 6;
    std::memcpy(to.sll_addr, frame.data(), 6);
    const ssize_t n =
        ::sendto(fd_, frame.data(), frame.size(), 0, reinterpret_cast<const sockaddr*>(&to), sizeof to);
    return n == static_cast<ssize_t>(frame.size());
}

std::size_t PacketSocket::send_batch(std::span<const std::span<const std::uint8_t>> frames,
                                     std::bitset<kMaxBatch>& refused) noexcept {
    refused.reset();
    const std::size_t n = std::min(frames.size(), kMaxBatch);
    sockaddr_ll to{};
    to.sll_family = AF_PACKET;
    to.sll_ifindex = ifindex_;
    to.sll_halen = 6;
    std::array<mmsghdr, kMaxBatch> msgs;
    std::array<iovec, kMaxBatch> iov;
    for (std::size_t i = 0; i < n; ++i) {
        iov[i] = iovec{const_cast<std::uint8_t*>(frames[i].data()), frames[i].size()};
        msgs[i] = mmsghdr{};
        msgs[i].msg_hdr.msg_name = &to;  // the link is the socket's; the destination is in each frame
        msgs[i].msg_hdr.msg_namelen = sizeof to;
        msgs[i].msg_hdr.msg_iov = &iov[i];
        msgs[i].msg_hdr.msg_iovlen = 1;
    }
    std::size_t off = 0, sent = 0;
    while (off < n) {
        const int r = ::sendmmsg(fd_, msgs.data() + off, static_cast<unsigned>(n - off), 0);
        if (r > 0) {
            off += static_cast<std::size_t>(r);
            sent += static_cast<std::size_t>(r);
        } else if (r < 0 && errno == EINTR) {
            continue;
        } else {
            refused.set(off);  // the frame at `off`; the rest of the batch is tried
            ++off;
        }
    }
    return sent;
}

}  // namespace vdc::rogue
