#include "forwarder.hpp"

#include <arpa/inet.h>
#include <linux/if_packet.h>
#include <net/ethernet.h>
#include <net/if.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <sys/prctl.h>
#include <sys/socket.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <cstring>
#include <ctime>
#include <spdlog/spdlog.h>

#include "lane.hpp"
#include "vdcbus/rt/clock.hpp"
#include "vdcbus/rt/realtime.hpp"
#include "vdcbus/support/percentile.hpp"

#ifndef PACKET_IGNORE_OUTGOING
#define PACKET_IGNORE_OUTGOING 23
#endif

namespace vdc::impair {
namespace {

using ojson = nlohmann::ordered_json;

class RawSocket {
public:
    explicit RawSocket(const std::string& ifname) : name_(ifname) {
        if (ifname.empty() || ifname.size() >= IFNAMSIZ) throw ForwarderError("interface '" + ifname + "': not a link name");
        // Protocol 0 until bound: an ETH_P_ALL socket would take every interface's frames meanwhile.
        fd_ = ::socket(AF_PACKET, SOCK_RAW | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
        if (fd_ < 0) fail("socket(AF_PACKET) (needs CAP_NET_RAW)");
        ifreq ifr{};
        std::strncpy(ifr.ifr_name, ifname.c_str(), IFNAMSIZ - 1);
        if (::ioctl(fd_, SIOCGIFINDEX, &ifr) < 0) fail("no such interface");
        ifindex_ = ifr.ifr_ifindex;
        const int on = 1;
        // Our own transmits on this interface are not frames to forward.
        if (::setsockopt(fd_, SOL_PACKET, PACKET_IGNORE_OUTGOING, &on, sizeof on) < 0)
            fail("PACKET_IGNORE_OUTGOING (kernel >= 4.20)");
        if (::setsockopt(fd_, SOL_SOCKET, SO_TIMESTAMPNS, &on, sizeof on) < 0) fail("SO_TIMESTAMPNS");
        const int rcvbuf = 4 << 20;
        ::setsockopt(fd_, SOL_SOCKET, SO_RCVBUFFORCE, &rcvbuf, sizeof rcvbuf);  // best effort
        sockaddr_ll sll{};
        sll.sll_family = AF_PACKET;
        sll.sll_protocol = htons(ETH_P_ALL);
        sll.sll_ifindex = ifindex_;
        if (::bind(fd_, reinterpret_cast<sockaddr*>(&sll), sizeof sll) < 0) fail("bind");
        // A frame for another station's MAC is still a frame on the wire.
        packet_mreq mr{};
        mr.mr_ifindex = ifindex_;
        mr.mr_type = PACKET_MR_PROMISC;
        if (::setsockopt(fd_, SOL_PACKET, PACKET_ADD_MEMBERSHIP, &mr, sizeof mr) < 0) fail("PACKET_MR_PROMISC");
    }
    RawSocket(const RawSocket&) = delete;
    RawSocket& operator=(const RawSocket&) = delete;
    ~RawSocket() {
        if (fd_ >= 0) ::close(fd_);
    }
    int fd() const noexcept { return fd_; }
    const std::string& name() const noexcept { return name_; }

    // One frame, non-blocking: its length as the kernel had it (more than buf.size() if it was
    // cut), 0 when none is waiting, -1 on an error (errno). rx_real_ns: the kernel's receive
    // time stamp (CLOCK_REALTIME), 0 if none came.
    long receive(std::span<std::uint8_t> buf, std::int64_t& rx_real_ns) noexcept {
        iovec iov{buf.data(), buf.size()};
        alignas(cmsghdr) char control[CMSG_SPACE(sizeof(timespec))];
        msghdr msg{};
        msg.msg_iov = &iov;
        msg.msg_iovlen = 1;
        msg.msg_control = control;
        msg.msg_controllen = sizeof control;
        const ssize_t n = ::recvmsg(fd_, &msg, MSG_DONTWAIT | MSG_TRUNC);
        if (n < 0) return errno == EAGAIN || errno == EINTR ? 0 : -1;
        rx_real_ns = 0;
        for (cmsghdr* c = CMSG_FIRSTHDR(&msg); c != nullptr; c = CMSG_NXTHDR(&msg, c))
            if (c->cmsg_level == SOL_SOCKET && c->cmsg_type == SCM_TIMESTAMPNS) {
                timespec t{};
                std::memcpy(&t, CMSG_DATA(c), sizeof t);
                rx_real_ns = std::int64_t{t.tv_sec} * 1'000'000'000 + t.tv_nsec;
            }
        return static_cast<long>(n);
    }
    bool send(std::span<const std::uint8_t> frame) noexcept {
        return ::send(fd_, frame.data(), frame.size(), MSG_DONTWAIT) == static_cast<ssize_t>(frame.size());
    }
    int pending_error() const noexcept {
        int e = 0;
        socklen_t l = sizeof e;
        ::getsockopt(fd_, SOL_SOCKET, SO_ERROR, &e, &l);
        return e;
    }

private:
    [[noreturn]] void fail(const std::string& what) {
        const int e = errno;
        if (fd_ >= 0) ::close(fd_);
        fd_ = -1;
        throw ForwarderError("interface " + name_ + ": " + what + ": " + std::strerror(e));
    }
    std::string name_;
    int fd_ = -1;
    int ifindex_ = 0;
};

std::int64_t realtime_ns() {
    timespec t{};
    ::clock_gettime(CLOCK_REALTIME, &t);
    return std::int64_t{t.tv_sec} * 1'000'000'000 + t.tv_nsec;
}

ojson spec_json(const ImpairSpec& s) {
    return ojson{{"text", to_string(s)},       {"drop_pct", s.drop_pct},       {"dup_pct", s.dup_pct},
                 {"reorder_pct", s.reorder_pct}, {"corrupt_pct", s.corrupt_pct}, {"delay_us", s.delay_ns / 1e3},
                 {"jitter_us", s.jitter_ns / 1e3}};
}

ojson lane_json(const Lane& l, const std::string& from, const std::string& to, std::uint64_t seed) {
    const LaneCounters& c = l.counters();
    ojson j{{"from", from}, {"to", to}, {"seed", seed}, {"spec", spec_json(l.spec())}};
    j["counters"] = ojson{{"received", c.received},     {"forwarded", c.forwarded}, {"dropped", c.dropped},
                          {"duplicated", c.duplicated}, {"reordered", c.reordered}, {"corrupted", c.corrupted},
                          {"delayed", c.delayed},       {"queue_full", c.queue_full}, {"send_errors", c.send_errors},
                          {"oversize", c.oversize}};
    // Still queued or held when it stopped: never sent.
    j["in_flight_at_exit"] = l.in_flight();
    const auto& late = l.lateness_ns();
    // How far past its release time a frame left: this forwarder's own latency.
    j["release_lateness_us"] =
        late.empty() ? ojson(nullptr)
                     : ojson{{"samples", late.size()},
                             {"p50", support::percentile(late, 50) / 1e3},
                             {"p99", support::percentile(late, 99) / 1e3},
                             {"max", support::percentile(late, 100) / 1e3}};
    return j;
}

}  // namespace

std::uint64_t lane_seed(std::uint64_t seed, int direction) {
    std::seed_seq s{static_cast<std::uint32_t>(seed), static_cast<std::uint32_t>(seed >> 32),
                    static_cast<std::uint32_t>(direction)};
    std::array<std::uint32_t, 2> out{};
    s.generate(out.begin(), out.end());
    return (std::uint64_t{out[0]} << 32) | out[1];
}

ojson run_forwarder(const ForwarderOptions& o, const std::atomic<int>& stop) {
    if (o.a == o.b) throw ForwarderError("--a and --b are the same interface " + o.a);
    RawSocket sa(o.a), sb(o.b);
    Lane ab(o.a_to_b, lane_seed(o.seed, 0), o.queue), ba(o.b_to_a, lane_seed(o.seed, 1), o.queue);
    rt::RealtimeSettings rs;
    rs.priority = o.priority;
    rs.cpu = o.cpu;
    rs.lock_memory = o.priority > 0;
    const rt::RealtimeReport rr = rt::apply_realtime(rs);
    if (!rr.warnings.empty()) spdlog::warn("{}", rr.warnings);
    ::prctl(PR_SET_TIMERSLACK, 1UL, 0, 0, 0);  // a frame's release time is kept to the µs
    spdlog::info("forwarding {} <-> {}: {} -> {} {}, {} -> {} {}, seed {}", o.a, o.b, o.a, o.b, to_string(o.a_to_b), o.b,
                 o.a, to_string(o.b_to_a), o.seed);

    const std::int64_t start = rt::now_ns();
    const std::int64_t end = o.duration_s > 0 ? start + static_cast<std::int64_t>(o.duration_s * 1e9) : Lane::kNever;
    std::array<std::uint8_t, 65536> scratch{};
    std::string ended = "duration";
    int exit_code = 0;
    auto drain = [&](RawSocket& from, Lane& lane) -> bool {
        // CLOCK_REALTIME stamps to the monotonic clock: one offset per batch.
        const std::int64_t offset = realtime_ns() - rt::now_ns();
        for (int i = 0; i < 256; ++i) {
            std::span<std::uint8_t> buf = lane.receive_buffer();
            const bool full = buf.empty();
            if (full) buf = scratch;
            std::int64_t rx_real = 0;
            const long n = from.receive(buf, rx_real);
            if (n == 0) return true;
            if (n < 0) {
                ended = "interface " + from.name() + ": " + std::strerror(errno);
                return false;
            }
            if (full) {
                lane.refuse_full();
                continue;
            }
            const std::int64_t now = rt::now_ns();
            const std::int64_t rx = rx_real > 0 ? std::min(rx_real - offset, now) : now;
            lane.accept(static_cast<std::size_t>(n), rx);
        }
        return true;
    };
    auto send_b = [&](std::span<const std::uint8_t> f) { return sb.send(f); };
    auto send_a = [&](std::span<const std::uint8_t> f) { return sa.send(f); };
    for (;;) {
        if (const int sig = stop.load()) {
            ended = "signal " + std::to_string(sig);
            break;
        }
        std::int64_t now = rt::now_ns();
        if (now >= end) break;
        ab.release(now, send_b);
        ba.release(now, send_a);
        const std::int64_t due = std::min({ab.next_due(), ba.next_due(), end, now + 100'000'000});
        const std::int64_t wait = std::max<std::int64_t>(due - rt::now_ns(), 0);
        pollfd p[2] = {{sa.fd(), POLLIN, 0}, {sb.fd(), POLLIN, 0}};
        timespec ts{static_cast<time_t>(wait / 1'000'000'000), static_cast<long>(wait % 1'000'000'000)};
        const int r = ::ppoll(p, 2, &ts, nullptr);
        if (r < 0) {
            if (errno == EINTR) continue;
            ended = std::string("ppoll: ") + std::strerror(errno);
            exit_code = 1;
            break;
        }
        bool ok = true;
        for (int i = 0; i < 2 && ok; ++i) {
            RawSocket& s = i == 0 ? sa : sb;
            if (p[i].revents & (POLLERR | POLLHUP | POLLNVAL)) {
                // The interface went down or away (a link deleted under us): nothing left to forward.
                const int e = s.pending_error();
                ended = "interface " + s.name() + ": " + (e ? std::strerror(e) : "error");
                ok = false;
            } else if (p[i].revents & POLLIN) {
                ok = i == 0 ? drain(sa, ab) : drain(sb, ba);
            }
        }
        if (!ok) {
            exit_code = 1;
            break;
        }
    }
    const std::int64_t stopped = rt::now_ns();
    ojson report{{"program", "vdc-impair"}, {"a", o.a}, {"b", o.b}, {"seed", o.seed}, {"queue_capacity", o.queue}};
    report["priority"] = o.priority;
    report["cpu"] = o.cpu;
    report["ran_s"] = 1e-9 * static_cast<double>(stopped - start);
    report["ended"] = ended;
    report["a_to_b"] = lane_json(ab, o.a, o.b, lane_seed(o.seed, 0));
    report["b_to_a"] = lane_json(ba, o.b, o.a, lane_seed(o.seed, 1));
    report["exit_code"] = exit_code;
    return report;
}

}  // namespace vdc::impair
