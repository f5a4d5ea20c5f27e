// bench_transport_rtt: round-trip latency of EthTransport between two network namespaces over
// a veth pair, against a minimal bare AF_PACKET echo measured in the same run (interleaved
// exchange by exchange, so machine noise hits both alike). Two shapes: one request -> one reply, and one
// request -> a burst of N replies (a master's broadcast answered by N modules). Needs root.
#include <arpa/inet.h>
#include <linux/if_packet.h>
#include <net/ethernet.h>
#include <net/if.h>
#include <sched.h>
#include <sys/mman.h>
#include <sys/socket.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <atomic>
#include <cstdio>
#include <cstring>
#include <memory>
#include <thread>
#include <vector>

#include "netns.hpp"
#include "vdcbus/drivers/eth_transport.hpp"

using namespace vdc::drv;
using vdc::test::NetNs;

namespace {
constexpr std::uint16_t kTransportType = 0x88B5;
constexpr std::uint16_t kBareType = 0x88B6;
const MacAddress kGroup{0x01, 0x76, 0x64, 0x63, 0x00, 0x01};
const MacAddress kMacA{0x02, 0x76, 0x64, 0x63, 0xcc, 0x01};
const MacAddress kMacB{0x02, 0x76, 0x64, 0x63, 0xcc, 0x02};

bool g_fifo = false;
void try_fifo(int prio) {
    sched_param sp{};
    sp.sched_priority = prio;
    if (pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp) == 0) g_fifo = true;
}

// ---- The bare baseline: what a hand-written SOEM-like loop does, nothing more. -------------
int bare_socket(const char* ifname) {
    const int fd = ::socket(AF_PACKET, SOCK_RAW, htons(kBareType));
    if (fd < 0) throw std::runtime_error("bare socket: " + std::string(std::strerror(errno)));
    sockaddr_ll sll{};
    sll.sll_family = AF_PACKET;
    sll.sll_protocol = htons(kBareType);
    sll.sll_ifindex = static_cast<int>(if_nametoindex(ifname));
    if (::bind(fd, reinterpret_cast<sockaddr*>(&sll), sizeof sll) != 0) throw std::runtime_error("bare bind");
    const int one = 1;
    setsockopt(fd, SOL_PACKET, PACKET_QDISC_BYPASS, &one, sizeof one);
    timeval tv{1, 0};  // so the echo thread notices the stop flag
    setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
    return fd;
}
void bare_frame(std::uint8_t* f, const MacAddress& dst, const MacAddress& src) {
    std::memcpy(f, dst.data(), 6);
    std::memcpy(f + 6, src.data(), 6);
    f[12] = kBareType >> 8;
    f[13] = kBareType & 0xff;
}

struct Stats {
    double median_us, p99_us, min_us;
};
Stats stats(std::vector<double>& v) {
    std::sort(v.begin(), v.end());
    auto at = [&](double q) { return v[std::min(v.size() - 1, static_cast<std::size_t>(q * (v.size() - 1) + 0.5))]; };
    return {at(0.5), at(0.99), v.front()};
}
}  // namespace

int main(int argc, char** argv) {
    CLI::App app{"Round-trip latency of EthTransport vs a bare AF_PACKET echo, veth between two namespaces"};
    int iterations = 5000;
    int burst = 12;
    int payload_len = 50;  // + 14-byte header = 64-byte frames
    bool json = false;
    app.add_option("--iterations", iterations, "round trips per shape and implementation")
        ->check(CLI::Range(100, 10'000'000));
    app.add_option("--burst", burst, "replies per request in the burst shape")->check(CLI::Range(1, 256));
    app.add_option("--payload", payload_len, "payload bytes per frame (after the 14-byte header)")
        ->check(CLI::Range(46, 1500));
    app.add_flag("--json", json, "print the results as one JSON object instead of a table");
    CLI11_PARSE(app, argc, argv);

    if (geteuid() != 0) {
        std::fprintf(stderr, "bench_transport_rtt: needs root (creates network namespaces and a veth pair)\n");
        return 2;
    }
    const bool locked = mlockall(MCL_CURRENT | MCL_FUTURE) == 0;
    vdc::test::remove_stale_namespaces();
    NetNs a("bench-a"), b("bench-b");
    vdc::test::add_veth(a, "bus0", to_string(kMacA), b, "bus0", to_string(kMacB));

    EthConfig cfg;
    cfg.interface = "bus0";
    cfg.ethertype = kTransportType;
    cfg.group = kGroup;
    auto ta = a.in([&] { return std::make_unique<EthTransport>(cfg); });
    auto tb = b.in([&] { return std::make_unique<EthTransport>(cfg); });
    const int bare_a = a.in([] { return bare_socket("bus0"); });
    const int bare_b = b.in([] { return bare_socket("bus0"); });

    std::atomic<bool> stop{false};
    std::atomic<int> n_replies{1};
    // Echo servers in namespace B (the socket, not the thread, carries the namespace).
    std::thread transport_echo([&] {
        try_fifo(79);
        std::vector<std::uint8_t> buf(2048);
        Received rx;
        while (!stop.load(std::memory_order_relaxed)) {
            if (tb->receive(buf, monotonic_now() + 100'000'000, rx) != Status::ok) continue;
            const int n = n_replies.load(std::memory_order_relaxed);
            for (int i = 0; i < n; ++i) {
                buf[0] = static_cast<std::uint8_t>(i);
                (void)tb->send(rx.source, std::span(buf.data(), rx.length));
            }
        }
    });
    std::thread bare_echo([&] {
        try_fifo(79);
        std::uint8_t f[2048];
        while (!stop.load(std::memory_order_relaxed)) {
            const ssize_t r = ::recv(bare_b, f, sizeof f, 0);
            if (r < 14) continue;
            MacAddress src;
            std::memcpy(src.data(), f + 6, 6);
            bare_frame(f, src, kMacB);
            const int n = n_replies.load(std::memory_order_relaxed);
            for (int i = 0; i < n; ++i) {
                f[14] = static_cast<std::uint8_t>(i);
                (void)::send(bare_b, f, static_cast<std::size_t>(r), 0);
            }
        }
    });

    struct Shape {
        const char* name;
        int replies;
        std::vector<double> bare, transport, bare_ppoll;
        int lost = 0;
    };
    std::vector<Shape> shapes{{"one_frame", 1, {}, {}, {}}, {"burst", burst, {}, {}, {}}};
    for (Shape& s : shapes) {
        s.bare.reserve(static_cast<std::size_t>(iterations));
        s.bare_ppoll.reserve(static_cast<std::size_t>(iterations));
        s.transport.reserve(static_cast<std::size_t>(iterations));
    }
    std::thread client([&] {
        try_fifo(80);
        std::vector<std::uint8_t> payload(static_cast<std::size_t>(payload_len), 0x5a);
        std::vector<std::uint8_t> buf(2048);
        std::vector<std::uint8_t> f(14 + payload.size());
        bare_frame(f.data(), kMacB, kMacA);
        // One exchange of each implementation per iteration, in rotating order, so load from
        // other processes on this shared VM hits all three alike.
        auto bare_rt = [&](Shape& sh) {
            // Bare: blocking send + blocking recv, no timestamps, no filtering.
            const MonoNs t0 = monotonic_now();
            (void)::send(bare_a, f.data(), f.size(), 0);
            for (int got = 0; got < sh.replies; ++got)
                if (::recv(bare_a, buf.data(), buf.size(), 0) < 0) return void(++sh.lost);
            sh.bare.push_back((monotonic_now() - t0) / 1e3);
        };
        auto bare_ppoll_rt = [&](Shape& sh) {
            // Bare, SOEM style: non-blocking recv, ppoll to an absolute deadline when empty
            // (what any deadline-driven receive must do; shows where the transport's cost is).
            const MonoNs t0 = monotonic_now();
            const MonoNs deadline = t0 + 1'000'000'000;
            (void)::send(bare_a, f.data(), f.size(), 0);
            for (int got = 0; got < sh.replies;) {
                if (::recv(bare_a, buf.data(), buf.size(), MSG_DONTWAIT) >= 0) {
                    ++got;
                    continue;
                }
                if (wait_readable(bare_a, deadline) <= 0) return void(++sh.lost);
            }
            sh.bare_ppoll.push_back((monotonic_now() - t0) / 1e3);
        };
        auto transport_rt = [&](Shape& sh) {
            Received rx;
            const MonoNs t0 = monotonic_now();
            const MonoNs deadline = t0 + 1'000'000'000;
            (void)ta->send(Address{kMacB, 0}, payload);
            for (int got = 0; got < sh.replies; ++got)
                if (ta->receive(buf, deadline, rx) != Status::ok) return void(++sh.lost);
            sh.transport.push_back((monotonic_now() - t0) / 1e3);
        };
        for (Shape& s : shapes) {
            n_replies = s.replies;
            usleep(1000);
            (void)ta->drain();
            for (int i = 0; i < iterations; ++i) {
                switch (i % 3) {
                    case 0: bare_rt(s); bare_ppoll_rt(s); transport_rt(s); break;
                    case 1: bare_ppoll_rt(s); transport_rt(s); bare_rt(s); break;
                    default: transport_rt(s); bare_rt(s); bare_ppoll_rt(s); break;
                }
            }
        }
    });
    client.join();
    stop = true;
    transport_echo.join();
    bare_echo.join();
    ::close(bare_a);
    ::close(bare_b);
    const Counters ca = ta->counters();

    if (json) std::printf("{\"benchmark\":\"transport_rtt\",\"link\":\"veth\",\"sched_fifo\":%s,\"mlockall\":%s,"
                          "\"iterations\":%d,\"frame_bytes\":%d,\"shapes\":[",
                          g_fifo ? "true" : "false", locked ? "true" : "false", iterations, payload_len + 14);
    else
        std::printf("transport round trip over veth, %d-byte frames, %d interleaved iterations, SCHED_FIFO %s, "
                    "mlockall %s\n"
                    "%-10s %8s %-10s %10s %10s %10s\n",
                    payload_len + 14, iterations, g_fifo ? "on" : "off (not permitted)", locked ? "on" : "off", "shape",
                    "replies", "impl", "median_us", "p99_us", "min_us");
    bool first = true;
    for (Shape& s : shapes) {
        const Stats bs = stats(s.bare), ts = stats(s.transport), ps = stats(s.bare_ppoll);
        const double rm = ts.median_us / bs.median_us, rp = ts.p99_us / bs.p99_us;
        const double rpm = ts.median_us / ps.median_us;
        if (json) {
            std::printf("%s{\"shape\":\"%s\",\"replies\":%d,\"samples\":%zu,\"lost\":%d,"
                        "\"bare\":{\"median_us\":%.2f,\"p99_us\":%.2f,\"min_us\":%.2f},"
                        "\"bare_ppoll\":{\"median_us\":%.2f,\"p99_us\":%.2f,\"min_us\":%.2f},"
                        "\"transport\":{\"median_us\":%.2f,\"p99_us\":%.2f,\"min_us\":%.2f},"
                        "\"ratio_median\":%.3f,\"ratio_p99\":%.3f,\"ratio_median_vs_bare_ppoll\":%.3f,"
                        "\"target_ratio_median\":1.1}",
                        first ? "" : ",", s.name, s.replies, s.transport.size(), s.lost, bs.median_us, bs.p99_us,
                        bs.min_us, ps.median_us, ps.p99_us, ps.min_us, ts.median_us, ts.p99_us, ts.min_us, rm, rp,
                        rpm);
        } else {
            std::printf("%-10s %8d %-10s %10.2f %10.2f %10.2f\n", s.name, s.replies, "bare", bs.median_us,
                        bs.p99_us, bs.min_us);
            std::printf("%-10s %8d %-10s %10.2f %10.2f %10.2f\n", s.name, s.replies, "bare_ppoll", ps.median_us,
                        ps.p99_us, ps.min_us);
            std::printf("%-10s %8d %-10s %10.2f %10.2f %10.2f\n", s.name, s.replies, "transport", ts.median_us,
                        ts.p99_us, ts.min_us);
            std::printf("%-10s %8s ratio transport/bare: median %.3f (target <= 1.1), p99 %.3f; "
                        "transport/bare_ppoll median %.3f; lost %d\n",
                        s.name, "", rm, rp, rpm, s.lost);
        }
        first = false;
    }
    if (json)
        std::printf("],\"transport_counters\":{\"sent\":%llu,\"received\":%llu,\"filtered\":%llu,"
                    "\"timed_out\":%llu,\"rx_queue_overflows\":%llu}}\n",
                    static_cast<unsigned long long>(ca.sent), static_cast<unsigned long long>(ca.received),
                    static_cast<unsigned long long>(ca.filtered), static_cast<unsigned long long>(ca.timed_out),
                    static_cast<unsigned long long>(ca.rx_queue_overflows));
    return 0;
}
