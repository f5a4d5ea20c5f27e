#include "floor.hpp"

#include <pthread.h>
#include <signal.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <memory>
#include <span>
#include <stdexcept>
#include <thread>

#include "vdcbus/drivers/eth_transport.hpp"
#include "vdcbus/drivers/netns.hpp"
#include "vdcbus/drivers/wait_set.hpp"
#include "vdcbus/master/limits.hpp"
#include "vdcbus/support/percentile.hpp"
#include "vdcbus/protocol/cyclic.hpp"
#include "vdcbus/protocol/ethernet.hpp"
#include "vdcbus/rt/realtime.hpp"

namespace vdc::hil {
namespace {

// The floor's own tag at the start of every payload instead of a vdc message: encoding and
// CRC are control work, which the floor leaves out. The rest of the payload is zeros.
enum Kind : std::uint8_t { kARequest = 1, kAReply, kB, kCReply, kD };
constexpr std::size_t kKindAt = 0, kAddressAt = 1, kCycleAt = 2;
constexpr std::size_t kTagBytes = 6;

// vdc-master's reply deadlines after the programmed wake-up (MasterOptions defaults).
constexpr double kADeadline = 0.35, kCDeadline = 0.8;
// The module thread's longest wait, so it sees the end of the run within it.
constexpr std::int64_t kModuleMaxWaitNs = 20'000'000;

double us(std::int64_t ns) { return static_cast<double>(ns) * 1e-3; }

void stamp(std::vector<std::uint8_t>& frame, std::uint32_t cycle) {
    std::memcpy(frame.data() + kCycleAt, &cycle, sizeof cycle);
}

std::vector<std::uint8_t> tagged(std::size_t bytes, Kind kind, std::uint8_t address) {
    std::vector<std::uint8_t> f(bytes, 0);
    f[kKindAt] = kind;
    f[kAddressAt] = address;
    return f;
}

// The RT threads leave SIGINT/SIGTERM/SIGHUP to the caller's thread (its handler sets `interrupt`).
void block_stop_signals() {
    sigset_t s;
    sigemptyset(&s);
    for (int sig : {SIGINT, SIGTERM, SIGHUP}) sigaddset(&s, sig);
    pthread_sigmask(SIG_BLOCK, &s, nullptr);
}

std::unique_ptr<drv::EthTransport> open_in(const std::string& ns, const drv::EthConfig& cfg, const char* role) {
    try {
        const drv::NetnsScope in(ns);
        return std::make_unique<drv::EthTransport>(cfg);
    } catch (const std::exception& e) {
        throw std::runtime_error(std::string("floor: ") + role + " in network namespace " + ns + ": " + e.what());
    }
}

// Receives until `n` replies of `kind` for `cycle` are in (one per address 1..n) or the
// deadline passes, like vdc-master's collect_replies. Replies of an earlier cycle (late) are
// discarded. Returns how many came.
std::size_t collect(drv::Transport& t, std::span<std::uint8_t> rx, Kind kind, std::uint32_t cycle, std::size_t n,
                    std::int64_t deadline) noexcept {
    std::uint64_t seen = 0;
    std::size_t got = 0;
    while (got < n) {
        drv::Received info;
        const drv::Status s = t.receive(rx, deadline, info);
        if (s == drv::Status::timed_out) break;
        if (s != drv::Status::ok) {
            if (rt::now_ns() >= deadline) break;
            continue;
        }
        if (info.length < kTagBytes || rx[kKindAt] != kind) continue;
        std::uint32_t c;
        std::memcpy(&c, rx.data() + kCycleAt, sizeof c);
        const std::size_t address = rx[kAddressAt];
        if (c != cycle || address < 1 || address > n) continue;  // late, or not a module of ours
        const std::uint64_t bit = std::uint64_t{1} << (address - 1);
        if (seen & bit) continue;  // duplicate
        seen |= bit;
        ++got;
    }
    return got;
}

FloorStats stats_of(std::vector<double>& samples, std::size_t count, std::uint64_t lost) {
    FloorStats s;
    const std::span<const double> v(samples.data(), count);
    s.p50_us = support::percentile(v, 50);
    s.p99_us = support::percentile(v, 99);
    s.max_us = support::percentile(v, 100);
    s.cycles = count;
    s.lost_replies = lost;
    return s;
}

void check_options(const FloorOptions& o, const FloorPayloads& p) {
    const std::size_t n = o.module_netns.size();
    if (o.master_netns.empty()) throw std::runtime_error("floor: no master network namespace given");
    if (n < 1 || n > master::kMaxModules)
        throw std::runtime_error("floor: " + std::to_string(n) + " module namespaces; 1 to " +
                                 std::to_string(master::kMaxModules) + " (what vdc-master handles)");
    if (!std::isfinite(o.rate_hz) || o.rate_hz < 1.0 || o.rate_hz > 100'000.0)
        throw std::runtime_error("floor: rate " + std::to_string(o.rate_hz) + " Hz; 1 to 100000");
    if (o.cycles < 1) throw std::runtime_error("floor: cycles must be at least 1");
    for (std::size_t b : {p.a_request, p.a_reply, p.b, p.c_reply, p.d})
        if (b < kTagBytes || b > proto::kEthMaxPayload)
            throw std::runtime_error("floor: payload of " + std::to_string(b) + " bytes; " +
                                     std::to_string(kTagBytes) + " to " + std::to_string(proto::kEthMaxPayload));
}

}  // namespace

FloorPayloads compact16_payloads(std::size_t n) {
    if (n < 1 || n > master::kMaxModules)
        throw std::runtime_error("floor: " + std::to_string(n) + " modules; 1 to " +
                                 std::to_string(master::kMaxModules) + " (what vdc-master handles)");
    proto::ProtocolConfig cfg;
    cfg.profile = proto::Profile::compact16;
    const proto::MessageContext ctx{};
    std::array<std::uint8_t, proto::kEthMaxPayload> buf{};
    std::array<CommB, master::kMaxModules> b{};
    std::array<CommD, master::kMaxModules> d{};
    const auto count = static_cast<std::uint8_t>(n);
    const proto::Encoded e[] = {
        proto::encode_a_request(buf, cfg, ctx, 1, count),
        proto::encode_a_reply(buf, cfg, ctx, 1, 0, CommA{}),
        proto::encode_b(buf, cfg, ctx, 1, std::span<const CommB>(b.data(), n)),
        proto::encode_c_reply(buf, cfg, ctx, 1, 0, CommC{}),
        proto::encode_d(buf, cfg, ctx, 1, std::span<const CommD>(d.data(), n)),
    };
    for (const proto::Encoded& x : e)
        if (!x.ok())
            throw std::runtime_error("floor: compact16 messages for " + std::to_string(n) +
                                     " modules do not encode (B and D must fit one frame each)");
    const auto padded = [](std::size_t len) { return std::max(len, proto::kEthMinPayload); };
    return {e[0].length, padded(e[1].length), e[2].length, padded(e[3].length), e[4].length};
}

FloorResult measure_floor(const FloorOptions& o) {
    const FloorPayloads pay = o.payload ? *o.payload : compact16_payloads(o.module_netns.size());
    check_options(o, pay);
    const std::size_t n = o.module_netns.size();

    // Sockets configured as vdc-master (defaults, recvmsg, kernel timestamps) and the module
    // host / vdc-moduled (wait before read, no timestamps, a receive ring) configure theirs.
    drv::EthConfig mc;
    mc.interface = o.interface;
    mc.ethertype = o.ethertype;
    mc.group = o.group;
    auto master_t = open_in(o.master_netns, mc, "master");
    master_t->set_wait_mode(drv::WaitMode::sleep);
    drv::EthConfig kc = mc;
    kc.read_first = false;
    kc.kernel_timestamps = false;
    kc.rx_ring_frames = o.rx_ring_frames;
    std::vector<std::unique_ptr<drv::EthTransport>> modules;
    drv::WaitSet waits(n);
    for (std::size_t k = 0; k < n; ++k) {
        modules.push_back(open_in(o.module_netns[k], kc, ("module " + std::to_string(k + 1)).c_str()));
        waits.add(modules.back()->wait_fd(), static_cast<std::uint32_t>(k));
    }
    for (std::size_t b : {pay.a_request, pay.b, pay.d})
        if (b > master_t->max_payload())
            throw std::runtime_error("floor: a " + std::to_string(b) + "-byte payload exceeds the MTU " +
                                     std::to_string(master_t->max_payload()) + " of " + o.interface + " in " +
                                     o.master_netns);

    const auto spin_cap = static_cast<std::int64_t>(0.8e9 / o.rate_hz);  // as the module host's cap
    // Everything the loops touch, allocated here.
    std::vector<std::uint8_t> tx_a = tagged(pay.a_request, kARequest, 0), tx_b = tagged(pay.b, kB, 0),
                              tx_d = tagged(pay.d, kD, 0);
    std::vector<std::vector<std::uint8_t>> a_reply, c_reply;
    for (std::size_t k = 0; k < n; ++k) {
        a_reply.push_back(tagged(pay.a_reply, kAReply, static_cast<std::uint8_t>(k + 1)));
        c_reply.push_back(tagged(pay.c_reply, kCReply, static_cast<std::uint8_t>(k + 1)));
    }
    std::vector<std::uint8_t> master_rx(proto::kEthMaxPayload), module_rx(proto::kEthMaxPayload);
    std::vector<std::uint32_t> ready(n);
    std::vector<double> one_us(o.cycles), four_us(o.cycles);
    std::size_t one_count = 0, four_count = 0;
    std::uint64_t one_lost = 0, four_lost = 0, master_send_errors = 0, module_send_errors = 0;
    std::string master_warnings, module_warnings;
    std::atomic<bool> module_ready{false}, stop{false};

    // The module side: one thread, one wait over every module's socket; each ready socket is
    // read until empty (the module host's serve()), A requests answered with an A reply, B with
    // a C reply, to the frame's sender (the master).
    std::thread module_thread([&] {
        block_stop_signals();
        rt::RealtimeSettings rs;
        rs.lock_memory = false;  // the master thread locks the process
        rs.priority = o.module_priority;
        rs.cpu = o.module_cpu;
        module_warnings = rt::apply_realtime(rs).warnings;
        module_ready.store(true, std::memory_order_release);
        auto serve = [&](std::size_t k, std::int64_t& last_frame) {
            drv::Transport& t = *modules[k];
            for (;;) {
                drv::Received info;
                const drv::Status s = t.try_receive(module_rx, info);
                if (s == drv::Status::truncated) continue;
                if (s != drv::Status::ok) break;
                last_frame = rt::now_ns();
                if (info.length < kTagBytes) continue;
                std::vector<std::uint8_t>* reply = module_rx[kKindAt] == kARequest ? &a_reply[k]
                                                   : module_rx[kKindAt] == kB      ? &c_reply[k]
                                                                                   : nullptr;
                if (!reply) continue;  // D: no reply
                std::memcpy(reply->data() + kCycleAt, module_rx.data() + kCycleAt, 4);
                if (t.send(info.source, *reply) != drv::Status::ok) ++module_send_errors;
            }
        };
        while (!stop.load(std::memory_order_relaxed)) {
            const int r = waits.wait(rt::now_ns() + kModuleMaxWaitNs, ready);
            const std::int64_t woke = rt::now_ns();
            if (r < 0) rt::sleep_until_ns(rt::now_ns() + 1'000'000);  // do not spin on a broken wait
            std::int64_t last_frame = 0;
            for (int j = 0; j < r; ++j) serve(ready[static_cast<std::size_t>(j)], last_frame);
            // Poll after a burst as the module host does (HostOptions::spin_ns, capped at 0.8 of
            // the period since the wake-up: HostOptions::spin_period_fraction).
            const std::int64_t spin_until = woke + spin_cap;
            while (o.module_spin_ns > 0 && last_frame != 0 && rt::now_ns() - last_frame < o.module_spin_ns &&
                   rt::now_ns() < spin_until && !stop.load(std::memory_order_relaxed))
                for (std::size_t k = 0; k < n; ++k) serve(k, last_frame);
        }
    });
    // The module thread is joined on every way out of here.
    struct Joiner {
        std::atomic<bool>& stop;
        std::thread& t;
        ~Joiner() {
            stop.store(true, std::memory_order_relaxed);
            if (t.joinable()) t.join();
        }
    } joiner{stop, module_thread};
    while (!module_ready.load(std::memory_order_acquire)) rt::sleep_until_ns(rt::now_ns() + 100'000);

    const std::int64_t period = std::llround(1e9 / o.rate_hz);
    const auto a_budget = static_cast<std::int64_t>(kADeadline * static_cast<double>(period));
    const auto c_budget = static_cast<std::int64_t>(kCDeadline * static_cast<double>(period));
    const drv::Address group{o.group, 0};

    std::thread master_thread([&] {
        block_stop_signals();
        rt::RealtimeSettings rs;
        rs.priority = o.master_priority;
        rs.cpu = o.master_cpu;
        master_warnings = rt::apply_realtime(rs).warnings;
        drv::Transport& t = *master_t;
        auto send = [&](std::vector<std::uint8_t>& f) {
            if (t.send(group, f) != drv::Status::ok) ++master_send_errors;
        };
        const std::size_t warm = 2 * o.warmup_cycles, total = warm + 2 * o.cycles;
        std::uint32_t cycle = 0;
        std::int64_t wake = rt::now_ns() + period;
        for (std::size_t i = 0; i < total; ++i) {
            if (o.interrupt && o.interrupt->load(std::memory_order_relaxed) != 0) break;
            rt::sleep_until_ns(wake);
            ++cycle;
            stamp(tx_a, cycle);
            const bool counted = i >= warm;
            if (i % 2 == 0) {
                // one_to_n: t0 just before the A request's send, t1 when the last reply has been
                // returned or the A deadline ended the wait (vdc-master's phase_a_us).
                const std::int64_t t0 = rt::now_ns();
                send(tx_a);
                const std::size_t got = collect(t, master_rx, kAReply, cycle, n, wake + a_budget);
                const std::int64_t t1 = rt::now_ns();
                if (counted) {
                    one_us[one_count++] = us(t1 - t0);
                    one_lost += n - got;
                }
            } else {
                // four_exchanges, vdc-master's comm_us: t_a just before the A request's send,
                // t_d just after the (last) D send returned, with the A replies awaited until
                // wake-up + 0.35 T and the C replies until wake-up + 0.8 T.
                const std::int64_t t_a = rt::now_ns();
                send(tx_a);
                const std::size_t got_a = collect(t, master_rx, kAReply, cycle, n, wake + a_budget);
                stamp(tx_b, cycle);
                send(tx_b);
                const std::size_t got_c = collect(t, master_rx, kCReply, cycle, n, wake + c_budget);
                stamp(tx_d, cycle);
                send(tx_d);
                const std::int64_t t_d = rt::now_ns();
                if (counted) {
                    four_us[four_count++] = us(t_d - t_a);
                    four_lost += 2 * n - got_a - got_c;
                }
            }
            wake += period;
            // An overrun skips the periods already past, as vdc-master does.
            const std::int64_t now = rt::now_ns();
            if (wake <= now) wake += ((now - wake) / period + 1) * period;
        }
    });
    master_thread.join();
    stop.store(true, std::memory_order_relaxed);
    module_thread.join();

    FloorResult r;
    r.one_to_n = stats_of(one_us, one_count, one_lost);
    r.four_exchanges = stats_of(four_us, four_count, four_lost);
    r.payload = pay;
    r.send_errors = master_send_errors + module_send_errors;
    r.realtime_warnings = master_warnings + module_warnings;
    return r;
}

}  // namespace vdc::hil
