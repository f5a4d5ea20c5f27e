// bench_transport_rtt: round-trip latency of EthTransport between two network namespaces over
// a veth pair, against a minimal bare AF_PACKET echo measured in the same run (interleaved
// exchange by exchange, so machine noise hits both alike). Two shapes: one request -> one reply, and one
// request -> a burst of N replies (a master's broadcast answered by N modules). The transport also
// runs with a PACKET_RX_RING on the side that collects the replies, sleeping and spinning. Needs root.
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
#include <functional>
#include <memory>
#include <thread>
#include <vector>

#include "netns.hpp"
#include "vdcbus/drivers/eth_transport.hpp"
#include "vdcbus/rt/clock.hpp"
#include "vdcbus/support/command_line.hpp"
#include "vdcbus/support/json_output.hpp"
#include "vdcbus/support/percentile.hpp"
#include "vdcbus/support/program_log.hpp"

using namespace vdc::drv;
using vdc::test::NetNs;

namespace {
constexpr std::uint16_t kTransportType = 0x88B5;
constexpr std::uint16_t kBareType = 0x88B6;
// Each transport variant on its own EtherType: a packet socket gets a copy of every frame of its
// type, so sharing one would queue every variant's replies on all the others.
constexpr std::uint16_t kRingType = 0x88B7;
constexpr std::uint16_t kRingSpinType = 0x88B8;
constexpr std::size_t kRingFrames = 256;  // >= the largest --burst: a burst never overflows it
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

// The implementations, in table order.
enum Impl { kBare, kBarePpoll, kTransport, kRing, kRingSpin, kImpls };
const char* const kImplName[kImpls] = {"bare", "bare_ppoll", "transport", "transport_ring", "transport_ring_spin"};

struct Stats {
    double median_us, p99_us, min_us;
};
Stats stats(std::vector<double>& v) {
    std::sort(v.begin(), v.end());
    return {vdc::support::percentile_of_sorted(v, 50), vdc::support::percentile_of_sorted(v, 99),
            vdc::support::percentile_of_sorted(v, 0)};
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
    vdc::support::add_version_flag(app, "bench_transport_rtt");
    if (const auto rc = vdc::support::parse_command_line(app, argc, argv)) return *rc;

    vdc::support::make_program_logger("bench_transport_rtt");
    if (geteuid() != 0) {
        spdlog::error("needs root (creates network namespaces and a veth pair)");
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
    // Ring variants: only the master side (A, which collects the replies) changes; B's echo is
    // the plain transport, as for `transport`.
    EthConfig ring_cfg = cfg, ring_echo_cfg = cfg;
    ring_cfg.ethertype = ring_echo_cfg.ethertype = kRingType;
    ring_cfg.rx_ring_frames = kRingFrames;
    EthConfig spin_cfg = ring_cfg, spin_echo_cfg = ring_echo_cfg;
    spin_cfg.ethertype = spin_echo_cfg.ethertype = kRingSpinType;
    auto ta_ring = a.in([&] { return std::make_unique<EthTransport>(ring_cfg); });
    auto tb_ring = b.in([&] { return std::make_unique<EthTransport>(ring_echo_cfg); });
    auto ta_spin = a.in([&] { return std::make_unique<EthTransport>(spin_cfg); });
    auto tb_spin = b.in([&] { return std::make_unique<EthTransport>(spin_echo_cfg); });
    ta_spin->set_wait_mode(WaitMode::spin);
    const int bare_a = a.in([] { return bare_socket("bus0"); });
    const int bare_b = b.in([] { return bare_socket("bus0"); });

    std::atomic<bool> stop{false};
    std::atomic<int> n_replies{1};
    // Echo servers in namespace B (the socket, not the thread, carries the namespace). One
    // thread per transport, each asleep in receive() while the others' exchanges run.
    auto transport_echo = [&](Transport& t) {
        try_fifo(79);
        std::vector<std::uint8_t> buf(2048);
        Received rx;
        while (!stop.load(std::memory_order_relaxed)) {
            if (t.receive(buf, vdc::rt::now_ns() + 100'000'000, rx) != Status::ok) continue;
            const int n = n_replies.load(std::memory_order_relaxed);
            for (int i = 0; i < n; ++i) {
                buf[0] = static_cast<std::uint8_t>(i);
                (void)t.send(rx.source, std::span(buf.data(), rx.length));
            }
        }
    };
    std::thread echo_plain(transport_echo, std::ref(*tb));
    std::thread echo_ring(transport_echo, std::ref(*tb_ring));
    std::thread echo_spin(transport_echo, std::ref(*tb_spin));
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
        std::vector<double> rtt[kImpls];  // us per exchange, indexed by Impl
        int lost = 0;
    };
    std::vector<Shape> shapes{{"one_frame", 1, {}, 0}, {"burst", burst, {}, 0}};
    for (Shape& s : shapes)
        for (auto& v : s.rtt) v.reserve(static_cast<std::size_t>(iterations));
    std::thread client([&] {
        try_fifo(80);
        std::vector<std::uint8_t> payload(static_cast<std::size_t>(payload_len), 0x5a);
        std::vector<std::uint8_t> buf(2048);
        std::vector<std::uint8_t> f(14 + payload.size());
        bare_frame(f.data(), kMacB, kMacA);
        // One exchange of each implementation per iteration, in rotating order, so load from
        // other processes on this shared VM hits all of them alike.
        auto bare_rt = [&](Shape& sh) {
            // Bare: blocking send + blocking recv, no timestamps, no filtering.
            const MonoNs t0 = vdc::rt::now_ns();
            (void)::send(bare_a, f.data(), f.size(), 0);
            for (int got = 0; got < sh.replies; ++got)
                if (::recv(bare_a, buf.data(), buf.size(), 0) < 0) return void(++sh.lost);
            sh.rtt[kBare].push_back((vdc::rt::now_ns() - t0) / 1e3);
        };
        auto bare_ppoll_rt = [&](Shape& sh) {
            // Bare, SOEM style: non-blocking recv, ppoll to an absolute deadline when empty
            // (what any deadline-driven receive must do; shows where the transport's cost is).
            const MonoNs t0 = vdc::rt::now_ns();
            const MonoNs deadline = t0 + 1'000'000'000;
            (void)::send(bare_a, f.data(), f.size(), 0);
            for (int got = 0; got < sh.replies;) {
                if (::recv(bare_a, buf.data(), buf.size(), MSG_DONTWAIT) >= 0) {
                    ++got;
                    continue;
                }
                if (wait_readable(bare_a, deadline) <= 0) return void(++sh.lost);
            }
            sh.rtt[kBarePpoll].push_back((vdc::rt::now_ns() - t0) / 1e3);
        };
        // The same exchange for each transport variant; only `t` differs.
        auto transport_rt = [&](Shape& sh, EthTransport& t, Impl impl) {
            Received rx;
            const MonoNs t0 = vdc::rt::now_ns();
            const MonoNs deadline = t0 + 1'000'000'000;
            (void)t.send(Address{kMacB, 0}, payload);
            for (int got = 0; got < sh.replies; ++got)
                if (t.receive(buf, deadline, rx) != Status::ok) return void(++sh.lost);
            sh.rtt[impl].push_back((vdc::rt::now_ns() - t0) / 1e3);
        };
        auto run = [&](Shape& sh, int impl) {
            switch (impl) {
                case kBare: return bare_rt(sh);
                case kBarePpoll: return bare_ppoll_rt(sh);
                case kTransport: return transport_rt(sh, *ta, kTransport);
                case kRing: return transport_rt(sh, *ta_ring, kRing);
                default: return transport_rt(sh, *ta_spin, kRingSpin);
            }
        };
        for (Shape& s : shapes) {
            n_replies = s.replies;
            usleep(1000);
            for (EthTransport* t : {ta.get(), ta_ring.get(), ta_spin.get()}) (void)t->drain();
            // Iteration i starts with implementation i % kImpls, so each takes every position
            // in the order equally often.
            for (int i = 0; i < iterations; ++i)
                for (int k = 0; k < kImpls; ++k) run(s, (i + k) % kImpls);
        }
    });
    client.join();
    stop = true;
    echo_plain.join();
    echo_ring.join();
    echo_spin.join();
    bare_echo.join();
    ::close(bare_a);
    ::close(bare_b);

    nlohmann::ordered_json out = {{"benchmark", "transport_rtt"},
                                  {"link", "veth"},
                                  {"sched_fifo", g_fifo},
                                  {"mlockall", locked},
                                  {"iterations", iterations},
                                  {"frame_bytes", payload_len + 14},
                                  {"rx_ring_frames", kRingFrames},
                                  {"shapes", nlohmann::ordered_json::array()}};
    if (!json)
        std::printf("transport round trip over veth, %d-byte frames, %d interleaved iterations, SCHED_FIFO %s, "
                    "mlockall %s; transport_ring*: %zu-frame PACKET_RX_RING on the receiving side\n"
                    "%-10s %8s %-19s %10s %10s %10s\n",
                    payload_len + 14, iterations, g_fifo ? "on" : "off (not permitted)", locked ? "on" : "off",
                    kRingFrames, "shape", "replies", "impl", "median_us", "p99_us", "min_us");
    for (Shape& s : shapes) {
        Stats st[kImpls];
        for (int k = 0; k < kImpls; ++k) st[k] = stats(s.rtt[k]);
        const Stats &bs = st[kBare], &ts = st[kTransport], &ps = st[kBarePpoll];
        const double rm = ts.median_us / bs.median_us, rp = ts.p99_us / bs.p99_us;
        const double rpm = ts.median_us / ps.median_us;
        // Ring variants against the plain transport (what the ring buys) and against bare.
        auto vs = [&](Impl impl, Impl base, bool p99) {
            return p99 ? st[impl].p99_us / st[base].p99_us : st[impl].median_us / st[base].median_us;
        };
        if (json) {
            nlohmann::ordered_json shape = {
                {"shape", s.name}, {"replies", s.replies}, {"samples", s.rtt[kTransport].size()}, {"lost", s.lost}};
            for (int k = 0; k < kImpls; ++k)
                shape[kImplName[k]] = {{"median_us", st[k].median_us},
                                       {"p99_us", st[k].p99_us},
                                       {"min_us", st[k].min_us},
                                       {"samples", s.rtt[k].size()}};
            shape["ratio_median"] = rm;
            shape["ratio_p99"] = rp;
            shape["ratio_median_vs_bare_ppoll"] = rpm;
            shape["target_ratio_median"] = 1.1;
            shape["ratio_median_ring_vs_transport"] = vs(kRing, kTransport, false);
            shape["ratio_p99_ring_vs_transport"] = vs(kRing, kTransport, true);
            shape["ratio_median_ring_vs_bare"] = vs(kRing, kBare, false);
            shape["ratio_p99_ring_vs_bare"] = vs(kRing, kBare, true);
            shape["ratio_median_ring_spin_vs_transport"] = vs(kRingSpin, kTransport, false);
            shape["ratio_p99_ring_spin_vs_transport"] = vs(kRingSpin, kTransport, true);
            shape["ratio_median_ring_spin_vs_bare"] = vs(kRingSpin, kBare, false);
            shape["ratio_p99_ring_spin_vs_bare"] = vs(kRingSpin, kBare, true);
            out["shapes"].push_back(shape);
        } else {
            for (int k = 0; k < kImpls; ++k)
                std::printf("%-10s %8d %-19s %10.2f %10.2f %10.2f\n", s.name, s.replies, kImplName[k],
                            st[k].median_us, st[k].p99_us, st[k].min_us);
            std::printf("%-10s %8s ratio transport/bare: median %.3f (target <= 1.1), p99 %.3f; "
                        "transport/bare_ppoll median %.3f; lost %d\n",
                        s.name, "", rm, rp, rpm, s.lost);
            for (Impl k : {kRing, kRingSpin})
                std::printf("%-10s %8s ratio %s/transport: median %.3f, p99 %.3f; %s/bare: median %.3f, p99 %.3f\n",
                            s.name, "", kImplName[k], vs(k, kTransport, false), vs(k, kTransport, true),
                            kImplName[k], vs(k, kBare, false), vs(k, kBare, true));
        }
    }
    if (json) {
        // Per master-side transport: timed_out counts its lost replies, rx_queue_overflows a
        // burst that did not fit (the ring's or the socket queue's).
        auto counters = [&](const char* name, EthTransport& t) {
            const Counters c = t.counters();
            out[std::string(name) + "_counters"] = {{"sent", c.sent},
                                                    {"received", c.received},
                                                    {"filtered", c.filtered},
                                                    {"timed_out", c.timed_out},
                                                    {"rx_queue_overflows", c.rx_queue_overflows}};
        };
        counters("transport", *ta);
        counters("transport_ring", *ta_ring);
        counters("transport_ring_spin", *ta_spin);
        vdc::support::write_json(out, "-");
    }
    return 0;
}
