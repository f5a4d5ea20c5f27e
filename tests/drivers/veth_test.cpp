// EthTransport on real kernel parts (label veth, needs root): a veth pair between two network
// namespaces, and a Linux bridge joining one master and three modules in their own namespaces;
// receiving through recvmsg and through PACKET_RX_RING, in both wait modes (VethRx, VethRing).
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <linux/if_packet.h>
#include <netinet/in.h>
#include <net/ethernet.h>
#include <net/if.h>
#include <sched.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cstring>
#include <memory>
#include <span>
#include <thread>
#include <vector>

#include "netns.hpp"
#include "vdcbus/drivers/eth_transport.hpp"

using namespace vdc::drv;
using vdc::test::NetNs;

namespace {
constexpr MonoNs kMs = 1'000'000;
// Deadline tolerance: never early (the contract); late by at most 20 ms. docs/design-notes.md: HZ=250
// (4 ms ticks), PREEMPT_DYNAMIC not RT, cyclictest max "several ms" on this shared 2-core VM.
// 20 ms = five ticks: generous for scheduling noise, small against a missed wake-up or a
// relative/absolute deadline mix-up (which would be off by the whole wait or never return).
constexpr MonoNs kLateTolerance = 20 * kMs;
// How long "nothing arrives" is awaited: a veth/bridge hop takes tens of microseconds
// (docs/design-notes.md: median 25 us round trip), so 50 ms is three orders of magnitude of margin.
constexpr MonoNs kSilence = 50 * kMs;

const MacAddress kGroup{0x01, 0x76, 0x64, 0x63, 0x00, 0x01};
const MacAddress kOtherGroup{0x01, 0x76, 0x64, 0x63, 0x00, 0x99};

MacAddress mac(std::uint8_t host) { return {0x02, 0x76, 0x64, 0x63, 0xaa, host}; }
std::string mac_str(std::uint8_t host) { return to_string(mac(host)); }

bool is_root() { return geteuid() == 0; }

std::unique_ptr<EthTransport> open_in(const NetNs& ns, const std::string& ifname, EthConfig cfg = {}) {
    cfg.interface = ifname;
    if (!cfg.group) cfg.group = kGroup;
    return ns.in([&] { return std::make_unique<EthTransport>(cfg); });
}

// A bare AF_PACKET socket that sends arbitrary Ethernet frames (for foreign traffic).
class RawSender {
public:
    RawSender(const NetNs& ns, const std::string& ifname) {
        fd_ = ns.in([&] {
            const int fd = ::socket(AF_PACKET, SOCK_RAW, htons(ETH_P_ALL));
            if (fd < 0) throw std::runtime_error("raw socket");
            sockaddr_ll sll{};
            sll.sll_family = AF_PACKET;
            sll.sll_protocol = htons(ETH_P_ALL);
            sll.sll_ifindex = static_cast<int>(if_nametoindex(ifname.c_str()));
            if (::bind(fd, reinterpret_cast<sockaddr*>(&sll), sizeof sll) != 0) throw std::runtime_error("bind");
            return fd;
        });
    }
    ~RawSender() { ::close(fd_); }
    void send(const MacAddress& dst, const MacAddress& src, std::uint16_t ethertype, std::size_t payload = 46) {
        std::array<std::uint8_t, 1514> f{};
        std::memcpy(f.data(), dst.data(), 6);
        std::memcpy(f.data() + 6, src.data(), 6);
        f[12] = static_cast<std::uint8_t>(ethertype >> 8);
        f[13] = static_cast<std::uint8_t>(ethertype & 0xff);
        ASSERT_EQ(::send(fd_, f.data(), 14 + payload, 0), static_cast<ssize_t>(14 + payload));
    }

private:
    int fd_ = -1;
};

std::array<std::uint8_t, 46> payload(std::uint8_t tag) {
    std::array<std::uint8_t, 46> p{};
    for (std::size_t i = 0; i < p.size(); ++i) p[i] = static_cast<std::uint8_t>(tag + i);
    return p;
}

class VethPair : public ::testing::Test {
protected:
    void SetUp() override {
        if (!is_root()) GTEST_SKIP() << "needs root (creates network namespaces and veth links)";
        vdc::test::remove_stale_namespaces();
        a_ = std::make_unique<NetNs>("a");
        b_ = std::make_unique<NetNs>("b");
        vdc::test::add_veth(*a_, "bus0", mac_str(1), *b_, "bus0", mac_str(2));
        a_->run("addr add 10.201.0.1/24 dev bus0");
        b_->run("addr add 10.201.0.2/24 dev bus0");
    }
    std::unique_ptr<NetNs> a_, b_;
};

class Bridge : public ::testing::Test {
protected:
    static constexpr int kModules = 3;
    void SetUp() override {
        if (!is_root()) GTEST_SKIP() << "needs root (creates network namespaces, veth links and a bridge)";
        vdc::test::remove_stale_namespaces();
        sw_ = std::make_unique<NetNs>("sw");
        // No STP (ports forward at once); no multicast snooping (our group is not IP multicast,
        // flood it to every port like an unmanaged switch).
        sw_->run("link add br0 type bridge stp_state 0 mcast_snooping 0");
        sw_->run("link set br0 up");
        for (int i = 0; i <= kModules; ++i) {
            nodes_.push_back(std::make_unique<NetNs>(i == 0 ? "master" : "m" + std::to_string(i)));
            const std::string port = "p" + std::to_string(i);
            vdc::test::add_veth(*sw_, port, "02:76:64:63:bb:0" + std::to_string(i), *nodes_.back(), "bus0",
                                mac_str(static_cast<std::uint8_t>(0x10 + i)));
            sw_->run("link set " + port + " master br0");
        }
        for (auto& n : nodes_) t_.push_back(open_in(*n, "bus0"));
    }
    std::unique_ptr<NetNs> sw_;
    std::vector<std::unique_ptr<NetNs>> nodes_;  // [0] master, [1..] modules
    std::vector<std::unique_ptr<EthTransport>> t_;
};
}  // namespace

TEST_F(VethPair, RoundTripReportsMacMtuSourceAndTimestamps) {
    auto ta = open_in(*a_, "bus0");
    auto tb = open_in(*b_, "bus0");
    EXPECT_EQ(ta->mac(), mac(1));
    EXPECT_EQ(tb->mac(), mac(2));
    EXPECT_EQ(ta->mtu(), 1500);
    EXPECT_EQ(ta->max_payload(), 1500u);

    std::array<std::uint8_t, 1500> buf{};
    Received rx;
    constexpr int rounds = 50;
    for (int r = 0; r < rounds; ++r) {
        const auto req = payload(static_cast<std::uint8_t>(r));
        const MonoNs t_send = vdc::rt::now_ns();
        ASSERT_EQ(ta->send(Address{kGroup, 0}, req), Status::ok);
        ASSERT_EQ(tb->receive(buf, vdc::rt::now_ns() + 500 * kMs, rx), Status::ok);
        ASSERT_EQ(rx.length, req.size());
        EXPECT_EQ(std::memcmp(buf.data(), req.data(), req.size()), 0);
        EXPECT_EQ(rx.source.mac, mac(1));
        EXPECT_EQ(rx.destination.mac, kGroup);
        // The kernel stamps arrival after our send and before we read it (1 ms slack for the
        // realtime->monotonic mapping, two clock reads apart).
        EXPECT_GE(rx.kernel_monotonic_ns, t_send - kMs);
        EXPECT_LE(rx.kernel_monotonic_ns, vdc::rt::now_ns() + kMs);
        EXPECT_GT(rx.kernel_realtime_ns, 0);
        const auto rep = payload(static_cast<std::uint8_t>(200 - r));
        ASSERT_EQ(tb->send(Address{ta->mac(), 0}, rep), Status::ok);
        ASSERT_EQ(ta->receive(buf, vdc::rt::now_ns() + 500 * kMs, rx), Status::ok);
        EXPECT_EQ(std::memcmp(buf.data(), rep.data(), rep.size()), 0);
        EXPECT_EQ(rx.source.mac, mac(2));
        EXPECT_EQ(rx.destination.mac, mac(1));
    }
    const Counters ca = ta->counters(), cb = tb->counters();
    EXPECT_EQ(ca.sent, static_cast<std::uint64_t>(rounds));
    EXPECT_EQ(ca.received, static_cast<std::uint64_t>(rounds));
    EXPECT_EQ(cb.sent, static_cast<std::uint64_t>(rounds));
    EXPECT_EQ(cb.received, static_cast<std::uint64_t>(rounds));
    EXPECT_EQ(ca.filtered + cb.filtered + ca.rx_queue_overflows + cb.rx_queue_overflows, 0u);
    EXPECT_EQ(ca.send_errors + cb.send_errors, 0u);
}

TEST_F(VethPair, DeadlinesFireOnTimeNeverEarly) {
    auto tb = open_in(*b_, "bus0");
    std::array<std::uint8_t, 64> buf{};
    Received rx;
    int n = 0;
    for (MonoNs wait : {0 * kMs, 1 * kMs, 2 * kMs, 5 * kMs, 10 * kMs, 20 * kMs}) {
        for (int rep = 0; rep < 3; ++rep, ++n) {
            const MonoNs deadline = vdc::rt::now_ns() + wait;
            ASSERT_EQ(tb->receive(buf, deadline, rx), Status::timed_out);
            const MonoNs now = vdc::rt::now_ns();
            EXPECT_GE(now, deadline) << "receive returned " << (deadline - now) << " ns early";
            EXPECT_LE(now - deadline, kLateTolerance) << "wait " << wait << " ns";
        }
    }
    EXPECT_EQ(tb->counters().timed_out, static_cast<std::uint64_t>(n));
}

TEST_F(VethPair, ForeignTrafficNeverReachesTheProtocol) {
    auto tb = open_in(*b_, "bus0");
    // Real ARP + IPv4 between the namespaces: a UDP datagram from A to B makes A's kernel
    // resolve B with ARP (request broadcast, reply unicast) and then send IPv4; B answers with
    // ICMP port unreachable. Two datagrams, waiting for ARP to settle.
    a_->in([] {
        const int s = ::socket(AF_INET, SOCK_DGRAM, 0);
        sockaddr_in to{};
        to.sin_family = AF_INET;
        to.sin_port = htons(9);
        inet_pton(AF_INET, "10.201.0.2", &to.sin_addr);
        for (int i = 0; i < 2; ++i) {
            ::sendto(s, "x", 1, 0, reinterpret_cast<sockaddr*>(&to), sizeof to);
            usleep(50000);
        }
        ::close(s);
    });
    const std::string neigh = [&] {
        FILE* p = popen(("ip -n " + a_->name() + " neigh show 10.201.0.2").c_str(), "r");
        char line[256] = {};
        if (p && fgets(line, sizeof line, p)) {
        }
        if (p) pclose(p);
        return std::string(line);
    }();
    EXPECT_NE(neigh.find(mac_str(2)), std::string::npos) << "ARP did not resolve B: " << neigh;
    RawSender raw(*a_, "bus0");
    raw.send(kBroadcastMac, mac(1), 0x0806);  // ARP EtherType, broadcast
    raw.send(mac(2), mac(1), 0x0800);         // IPv4 EtherType, to B
    raw.send(kGroup, mac(1), 0x88B6);         // the other local experimental EtherType, our group
    raw.send(mac(2), mac(1), 0x86DD);         // IPv6 EtherType, to B
    // Our EtherType, but not addressed to B: these reach the socket and must be filtered.
    raw.send(kOtherGroup, mac(1), 0x88B5);
    raw.send(mac(0x77), mac(1), 0x88B5);
    // Then the one frame for us.
    const auto ours = payload(0x5a);
    auto ta = open_in(*a_, "bus0");
    ASSERT_EQ(ta->send(Address{kGroup, 0}, ours), Status::ok);

    std::array<std::uint8_t, 1500> buf{};
    Received rx;
    ASSERT_EQ(tb->receive(buf, vdc::rt::now_ns() + 500 * kMs, rx), Status::ok);
    EXPECT_EQ(std::memcmp(buf.data(), ours.data(), ours.size()), 0);
    EXPECT_EQ(rx.source.mac, mac(1));
    EXPECT_EQ(tb->receive(buf, vdc::rt::now_ns() + kSilence, rx), Status::timed_out);
    const Counters c = tb->counters();
    EXPECT_EQ(c.received, 1u);
    EXPECT_EQ(c.filtered, 2u) << "the other-group and other-host 0x88B5 frames";
    EXPECT_EQ(c.rx_queue_overflows, 0u);
}

TEST_F(VethPair, MtuTooSmallSaysTheNeededMtu) {
    EthConfig cfg;
    cfg.min_mtu = 9000;
    try {
        open_in(*b_, "bus0", cfg);
        FAIL() << "MTU 1500 accepted for min_mtu 9000";
    } catch (const TransportError& e) {
        EXPECT_EQ(e.kind(), TransportError::Kind::mtu_too_small);
        const std::string w = e.what();
        EXPECT_NE(w.find("MTU 1500"), std::string::npos) << w;
        EXPECT_NE(w.find("ip link set bus0 mtu 9000"), std::string::npos) << w;
    }
    cfg.min_mtu = 1500;
    cfg.busy_poll_us = 50;  // root may set SO_BUSY_POLL
    EXPECT_NO_THROW(open_in(*b_, "bus0", cfg));
    try {
        open_in(*b_, "nosuch0");
        FAIL();
    } catch (const TransportError& e) {
        EXPECT_EQ(e.kind(), TransportError::Kind::no_such_interface);
    }
}

TEST_F(VethPair, KernelDropsAreCountedAndEverySentFrameIsAccounted) {
    auto ta = open_in(*a_, "bus0");
    EthConfig small;
    small.rcvbuf_bytes = 1;  // the kernel clamps to its minimum (a few KiB): a handful of frames
    auto tb = open_in(*b_, "bus0", small);
    std::array<std::uint8_t, 1000> big{};
    constexpr int n = 100;
    for (int i = 0; i < n; ++i) ASSERT_EQ(ta->send(Address{kGroup, 0}, big), Status::ok);
    std::array<std::uint8_t, 1500> buf{};
    Received rx;
    while (tb->receive(buf, vdc::rt::now_ns() + kSilence, rx) == Status::ok) {
    }
    const Counters c = tb->counters();
    EXPECT_GT(c.rx_queue_overflows, 0u);
    EXPECT_EQ(c.received + c.rx_queue_overflows, static_cast<std::uint64_t>(n));
    EXPECT_EQ(ta->counters().sent, static_cast<std::uint64_t>(n));
}

TEST_F(VethPair, TruncationTooLargeAndDrain) {
    auto ta = open_in(*a_, "bus0");
    auto tb = open_in(*b_, "bus0");
    std::array<std::uint8_t, 1501> too_big{};
    EXPECT_EQ(ta->send(Address{kGroup, 0}, too_big), Status::too_large);
    EXPECT_EQ(ta->counters().send_errors, 1u);
    std::array<std::uint8_t, 300> big{};
    big[7] = 77;
    ASSERT_EQ(ta->send(Address{kGroup, 0}, big), Status::ok);
    std::array<std::uint8_t, 8> small{};
    Received rx;
    ASSERT_EQ(tb->receive(small, vdc::rt::now_ns() + 500 * kMs, rx), Status::truncated);
    EXPECT_EQ(rx.length, 8u);
    EXPECT_EQ(rx.wire_length, 300u);
    EXPECT_EQ(small[7], 77);
    for (int i = 0; i < 5; ++i) ASSERT_EQ(ta->send(Address{kGroup, 0}, big), Status::ok);
    // Veth delivers through the backlog softirq; give it a moment so all five are queued.
    usleep(20000);
    EXPECT_EQ(tb->drain(), 5u);
    EXPECT_EQ(tb->receive(small, vdc::rt::now_ns() + kSilence, rx), Status::timed_out);
}

TEST_F(Bridge, MasterBroadcastReachesEveryModuleRepliesReachOnlyTheMaster) {
    EthTransport& master = *t_[0];
    std::array<std::uint8_t, 1500> buf{};
    Received rx;
    constexpr int rounds = 30;
    for (int r = 0; r < rounds; ++r) {
        const auto req = payload(static_cast<std::uint8_t>(r));
        ASSERT_EQ(master.send(Address{kGroup, 0}, req), Status::ok);
        for (int m = 1; m <= kModules; ++m) {
            ASSERT_EQ(t_[m]->receive(buf, vdc::rt::now_ns() + 500 * kMs, rx), Status::ok) << "module " << m;
            EXPECT_EQ(std::memcmp(buf.data(), req.data(), req.size()), 0);
            EXPECT_EQ(rx.source.mac, master.mac());
            const auto rep = payload(static_cast<std::uint8_t>(100 + m));
            ASSERT_EQ(t_[m]->send(Address{master.mac(), 0}, rep), Status::ok);
        }
        bool seen[kModules + 1] = {};
        for (int k = 0; k < kModules; ++k) {
            ASSERT_EQ(master.receive(buf, vdc::rt::now_ns() + 500 * kMs, rx), Status::ok);
            const int m = buf[0] - 100;
            ASSERT_GE(m, 1);
            ASSERT_LE(m, kModules);
            EXPECT_FALSE(seen[m]) << "duplicate reply of module " << m;
            seen[m] = true;
            EXPECT_EQ(rx.source.mac, t_[m]->mac());
            EXPECT_EQ(rx.destination.mac, master.mac());
        }
    }
    // No module ever saw another module's reply (the master saw each exactly once above).
    for (int m = 1; m <= kModules; ++m) {
        EXPECT_EQ(t_[m]->receive(buf, vdc::rt::now_ns() + kSilence, rx), Status::timed_out) << "module " << m;
        const Counters c = t_[m]->counters();
        EXPECT_EQ(c.received, static_cast<std::uint64_t>(rounds)) << "module " << m;
        EXPECT_EQ(c.sent, static_cast<std::uint64_t>(rounds));
        EXPECT_EQ(c.rx_queue_overflows, 0u);
    }
    EXPECT_EQ(master.receive(buf, vdc::rt::now_ns() + kSilence, rx), Status::timed_out);
    const Counters cm = master.counters();
    EXPECT_EQ(cm.sent, static_cast<std::uint64_t>(rounds));
    EXPECT_EQ(cm.received, static_cast<std::uint64_t>(rounds * kModules));
    EXPECT_EQ(cm.filtered, 0u);
    EXPECT_EQ(cm.rx_queue_overflows, 0u);
}

TEST_F(Bridge, ForeignTrafficOnTheBridgeIsFilteredOrNeverArrives) {
    RawSender raw(*nodes_[0], "bus0");
    const MacAddress master_mac = t_[0]->mac();
    raw.send(kBroadcastMac, master_mac, 0x0806);
    raw.send(kGroup, master_mac, 0x88B6);
    raw.send(kGroup, master_mac, 0x0800);
    raw.send(kOtherGroup, master_mac, 0x88B5);  // flooded to every port, filtered by each module
    std::array<std::uint8_t, 1500> buf{};
    Received rx;
    for (int m = 1; m <= kModules; ++m) {
        EXPECT_EQ(t_[m]->receive(buf, vdc::rt::now_ns() + kSilence, rx), Status::timed_out);
        EXPECT_EQ(t_[m]->counters().received, 0u);
        EXPECT_EQ(t_[m]->counters().filtered, 1u) << "module " << m;
    }
}

// ---- Receive through PACKET_RX_RING (EthConfig::rx_ring_frames) and WaitMode::spin ----------
// The ring and recvmsg paths must be indistinguishable to the caller, so the tests of the
// shared contract run over both (rx_ring_frames 0 = recvmsg, 8 = a ring much smaller than the
// traffic, so it wraps many times); what only a ring does (a burst past its size is dropped)
// has its own fixture.
namespace {
// A payload of `len` bytes that names its sequence number (first 4 bytes) and whose other bytes
// depend on it too, so a stale slot or a shifted copy cannot pass a memcmp.
std::vector<std::uint8_t> frame(std::uint32_t seq, std::size_t len) {
    std::vector<std::uint8_t> p(len);
    for (std::size_t i = 0; i < len; ++i) p[i] = static_cast<std::uint8_t>(seq * 31 + i * 7 + 1);
    std::memcpy(p.data(), &seq, std::min<std::size_t>(4, len));
    return p;
}
std::uint32_t seq_of(const std::uint8_t* p) {
    std::uint32_t s;
    std::memcpy(&s, p, 4);
    return s;
}
// 46..1500 bytes, every tenth a full-MTU frame: slot contents of different lengths follow
// each other, and the largest frame the ring slot must hold is among them.
std::size_t length_of(std::uint32_t seq) { return seq % 10 == 9 ? 1500 : 46 + (seq * 151) % 1455; }

::testing::AssertionResult same_frame(const std::vector<std::uint8_t>& sent, std::span<const std::uint8_t> buf,
                                      const Received& rx) {
    if (rx.length != sent.size() || rx.wire_length != sent.size())
        return ::testing::AssertionFailure() << "length " << rx.length << ", wire_length " << rx.wire_length
                                             << ", sent " << sent.size() << " bytes (seq " << seq_of(sent.data())
                                             << ")";
    if (std::memcmp(buf.data(), sent.data(), sent.size()) != 0)
        return ::testing::AssertionFailure() << "payload differs: got seq " << seq_of(buf.data()) << ", sent seq "
                                             << seq_of(sent.data());
    return ::testing::AssertionSuccess();
}

// Voluntary context switches of the calling thread so far (it went to sleep in the kernel);
// being preempted counts as involuntary and does not show here.
long voluntary_switches() {
    rusage ru{};
    getrusage(RUSAGE_THREAD, &ru);
    return ru.ru_nvcsw;
}

// Keeps the calling thread on the CPU it is on for the scope. Frames sent back to back are only
// guaranteed to reach the peer in order if they pass one CPU's backlog queue: a thread that
// migrates between two sends may put them on two CPUs' backlogs, processed independently.
class PinToThisCpu {
public:
    PinToThisCpu() {
        if (sched_getaffinity(0, sizeof old_, &old_) != 0) return;
        cpu_set_t one;
        CPU_ZERO(&one);
        CPU_SET(sched_getcpu(), &one);
        pinned_ = sched_setaffinity(0, sizeof one, &one) == 0;
    }
    ~PinToThisCpu() {
        if (pinned_) sched_setaffinity(0, sizeof old_, &old_);
    }
    PinToThisCpu(const PinToThisCpu&) = delete;
    PinToThisCpu& operator=(const PinToThisCpu&) = delete;

private:
    cpu_set_t old_{};
    bool pinned_ = false;
};

// A burst may still sit in the veth backlog (softirq) after send() returned. The ring drops
// only once it is full, so `n` counted drops mean the kernel has handled every frame up to the
// n-th dropped one: wait for that (bounded: 2 s is far past any softirq delay) instead of a
// fixed sleep. Returns false on timeout; the caller's exact assertions then say what was seen.
bool wait_for_overflows(EthTransport& t, std::uint64_t n) {
    const MonoNs until = vdc::rt::now_ns() + 2000 * kMs;
    while (t.counters().rx_queue_overflows < n) {
        if (vdc::rt::now_ns() > until) return false;
        usleep(1000);
    }
    return true;
}

class VethRx : public VethPair, public ::testing::WithParamInterface<std::size_t> {
protected:
    EthConfig rx_cfg() const {
        EthConfig c;
        c.rx_ring_frames = GetParam();
        return c;
    }
};

class VethRing : public VethPair {
protected:
    static constexpr int kRing = 8;
    void SetUp() override {
        VethPair::SetUp();
        if (IsSkipped()) return;
        // At MTU 1500 a slot is 2 KiB, two per 4 KiB page, so asking for 8 slots gives exactly 8
        // (packet_rx_ring.cpp rounds up to whole blocks; with larger pages the ring is larger).
        if (sysconf(_SC_PAGESIZE) != 4096) GTEST_SKIP() << "expects 4 KiB pages (ring of exactly 8 slots)";
    }
    EthConfig ring_cfg() const {
        EthConfig c;
        c.rx_ring_frames = kRing;
        return c;
    }
};
}  // namespace

INSTANTIATE_TEST_SUITE_P(RecvmsgAndRing, VethRx, ::testing::Values(std::size_t{0}, std::size_t{8}),
                         [](const ::testing::TestParamInfo<std::size_t>& info) {
                             return info.param == 0 ? std::string("recvmsg") : "ring" + std::to_string(info.param);
                         });

TEST_P(VethRx, FramesArriveByteExactInOrderFarPastTheRingSize) {
    auto ta = open_in(*a_, "bus0", rx_cfg());
    auto tb = open_in(*b_, "bus0", rx_cfg());
    std::array<std::uint8_t, 1500> buf{};
    Received rx;
    // 1. One at a time, 100 round trips: each end's 8-slot ring wraps 12 times.
    constexpr std::uint32_t kRounds = 100;
    for (std::uint32_t r = 0; r < kRounds; ++r) {
        const auto req = frame(r, length_of(r));
        const MonoNs t_send = vdc::rt::now_ns();
        ASSERT_EQ(ta->send(Address{kGroup, 0}, req), Status::ok);
        buf.fill(0xee);
        ASSERT_EQ(tb->receive(buf, vdc::rt::now_ns() + 500 * kMs, rx), Status::ok) << "frame " << r;
        ASSERT_TRUE(same_frame(req, buf, rx)) << "frame " << r;
        EXPECT_EQ(rx.source.mac, mac(1));
        EXPECT_EQ(rx.destination.mac, kGroup);
        // Kernel arrival time: after our send, before we read it (1 ms slack for the
        // realtime->monotonic mapping, as in RoundTripReportsMacMtuSourceAndTimestamps).
        EXPECT_GE(rx.kernel_monotonic_ns, t_send - kMs);
        EXPECT_LE(rx.kernel_monotonic_ns, vdc::rt::now_ns() + kMs);
        // Both stamps are the same instant (same slack).
        EXPECT_NEAR(realtime_to_monotonic(rx.kernel_realtime_ns), rx.kernel_monotonic_ns, kMs);
        const auto rep = frame(1000 + r, length_of(r + 1));
        ASSERT_EQ(tb->send(Address{ta->mac(), 0}, rep), Status::ok);
        buf.fill(0xee);
        ASSERT_EQ(ta->receive(buf, vdc::rt::now_ns() + 500 * kMs, rx), Status::ok) << "reply " << r;
        ASSERT_TRUE(same_frame(rep, buf, rx)) << "reply " << r;
        EXPECT_EQ(rx.source.mac, mac(2));
        EXPECT_EQ(rx.destination.mac, mac(1));
    }
    // 2. Batches of 5 sent back to back, then read: several frames wait in the ring at once and,
    // 5 and 8 being coprime, the batch boundary visits every slot.
    std::uint32_t seq = kRounds;
    for (int batch = 0; batch < 20; ++batch) {
        std::vector<std::vector<std::uint8_t>> sent;
        {
            PinToThisCpu pin;
            for (int i = 0; i < 5; ++i, ++seq) {
                sent.push_back(frame(seq, length_of(seq)));
                ASSERT_EQ(ta->send(Address{tb->mac(), 0}, sent.back()), Status::ok);
            }
        }
        for (const auto& want : sent) {
            buf.fill(0xee);
            ASSERT_EQ(tb->receive(buf, vdc::rt::now_ns() + 500 * kMs, rx), Status::ok) << "batch " << batch;
            ASSERT_TRUE(same_frame(want, buf, rx)) << "batch " << batch;
            EXPECT_EQ(rx.source.mac, mac(1));
            EXPECT_EQ(rx.destination.mac, mac(2));
        }
    }
    EXPECT_EQ(tb->receive(buf, vdc::rt::now_ns() + kSilence, rx), Status::timed_out) << "a frame came twice";
    const Counters ca = ta->counters(), cb = tb->counters();
    EXPECT_EQ(cb.received, 200u);
    EXPECT_EQ(ca.received, 100u);
    EXPECT_EQ(ca.filtered + cb.filtered + ca.truncated + cb.truncated, 0u);
    EXPECT_EQ(ca.rx_queue_overflows + cb.rx_queue_overflows, 0u);
}

TEST_P(VethRx, ForeignTrafficIsFilteredAsWithRecvmsg) {
    auto ta = open_in(*a_, "bus0");
    auto tb = open_in(*b_, "bus0", rx_cfg());
    RawSender raw(*a_, "bus0");
    std::array<std::uint8_t, 1500> buf{};
    Received rx;
    // Per round: four frames of other EtherTypes (the socket's bind keeps them out), two of our
    // EtherType not addressed to B (they reach the socket or ring and must be filtered), then
    // ours; 20 rounds put 60 frames through the 8-slot ring, filtered ones included.
    constexpr std::uint32_t kRounds = 20;
    for (std::uint32_t r = 0; r < kRounds; ++r) {
        raw.send(kBroadcastMac, mac(1), 0x0806);
        raw.send(mac(2), mac(1), 0x0800);
        raw.send(kGroup, mac(1), 0x88B6);
        raw.send(mac(2), mac(1), 0x86DD);
        raw.send(kOtherGroup, mac(1), 0x88B5);
        raw.send(mac(0x77), mac(1), 0x88B5);
        const auto ours = frame(r, 46 + r);
        const MacAddress to = r % 2 ? tb->mac() : kGroup;
        ASSERT_EQ(ta->send(Address{to, 0}, ours), Status::ok);
        ASSERT_EQ(tb->receive(buf, vdc::rt::now_ns() + 500 * kMs, rx), Status::ok) << "round " << r;
        ASSERT_TRUE(same_frame(ours, buf, rx)) << "round " << r;
        EXPECT_EQ(rx.source.mac, mac(1));
        EXPECT_EQ(rx.destination.mac, to);
    }
    // Also takes any filtered frame still queued behind the last one of ours.
    EXPECT_EQ(tb->receive(buf, vdc::rt::now_ns() + kSilence, rx), Status::timed_out);
    const Counters c = tb->counters();
    EXPECT_EQ(c.received, kRounds);
    EXPECT_EQ(c.filtered, 2 * kRounds) << "the other-group and other-host 0x88B5 frames";
    EXPECT_EQ(c.rx_queue_overflows, 0u);
}

TEST_P(VethRx, TruncationKeepsTheFirstBytesAsWithRecvmsg) {
    auto ta = open_in(*a_, "bus0");
    auto tb = open_in(*b_, "bus0", rx_cfg());
    const auto big = frame(7, 300);
    Received rx;
    // Into 8 bytes: truncated, the first 8 bytes kept, the length on the wire reported.
    ASSERT_EQ(ta->send(Address{kGroup, 0}, big), Status::ok);
    std::array<std::uint8_t, 8> small{};
    ASSERT_EQ(tb->receive(small, vdc::rt::now_ns() + 500 * kMs, rx), Status::truncated);
    EXPECT_EQ(rx.length, 8u);
    EXPECT_EQ(rx.wire_length, 300u);
    EXPECT_EQ(std::memcmp(small.data(), big.data(), 8), 0);
    EXPECT_EQ(rx.source.mac, mac(1));
    EXPECT_EQ(rx.destination.mac, kGroup);
    // The boundary: one byte short is truncated and nothing is written past the buffer given;
    // exactly the frame's size is not truncated.
    std::vector<std::uint8_t> buf(400, 0xee);
    ASSERT_EQ(ta->send(Address{kGroup, 0}, big), Status::ok);
    ASSERT_EQ(tb->receive(std::span(buf.data(), 299), vdc::rt::now_ns() + 500 * kMs, rx), Status::truncated);
    EXPECT_EQ(rx.length, 299u);
    EXPECT_EQ(rx.wire_length, 300u);
    EXPECT_EQ(std::memcmp(buf.data(), big.data(), 299), 0);
    EXPECT_EQ(buf[299], 0xee) << "wrote past the caller's buffer";
    ASSERT_EQ(ta->send(Address{kGroup, 0}, big), Status::ok);
    ASSERT_EQ(tb->receive(std::span(buf.data(), 300), vdc::rt::now_ns() + 500 * kMs, rx), Status::ok);
    EXPECT_TRUE(same_frame(big, buf, rx));
    // A truncated frame is consumed: the next receive gets the next frame.
    const auto next = frame(8, 46);
    ASSERT_EQ(ta->send(Address{kGroup, 0}, next), Status::ok);
    ASSERT_EQ(tb->receive(buf, vdc::rt::now_ns() + 500 * kMs, rx), Status::ok);
    EXPECT_TRUE(same_frame(next, buf, rx));
    const Counters c = tb->counters();
    EXPECT_EQ(c.truncated, 2u);
    EXPECT_EQ(c.received, 2u);
}

TEST_P(VethRx, DrainEmptiesTheQueueAndReceivingContinues) {
    auto ta = open_in(*a_, "bus0");
    auto tb = open_in(*b_, "bus0", rx_cfg());
    std::array<std::uint8_t, 1500> buf{};
    Received rx;
    EXPECT_EQ(tb->drain(), 0u);
    for (std::uint32_t i = 0; i < 5; ++i) ASSERT_EQ(ta->send(Address{kGroup, 0}, frame(i, 46)), Status::ok);
    // As in TruncationTooLargeAndDrain: let the backlog softirq queue all five.
    usleep(20000);
    EXPECT_EQ(tb->drain(), 5u);
    EXPECT_EQ(tb->drain(), 0u);
    EXPECT_EQ(tb->receive(buf, vdc::rt::now_ns() + kSilence, rx), Status::timed_out);
    // Still in step after the drain: the next frames arrive, in order.
    std::vector<std::vector<std::uint8_t>> sent;
    {
        PinToThisCpu pin;
        for (std::uint32_t i = 0; i < 3; ++i) {
            sent.push_back(frame(100 + i, 60));
            ASSERT_EQ(ta->send(Address{kGroup, 0}, sent.back()), Status::ok);
        }
    }
    for (const auto& want : sent) {
        ASSERT_EQ(tb->receive(buf, vdc::rt::now_ns() + 500 * kMs, rx), Status::ok);
        EXPECT_TRUE(same_frame(want, buf, rx));
    }
    const Counters c = tb->counters();
    EXPECT_EQ(c.drained, 5u);
    EXPECT_EQ(c.received, 3u);
}

TEST_P(VethRx, DeadlinesNeverEarlyInBothWaitModesAndSpinNeverSleeps) {
    auto tb = open_in(*b_, "bus0", rx_cfg());
    std::array<std::uint8_t, 64> buf{};
    Received rx;
    int n = 0;
    for (WaitMode mode : {WaitMode::sleep, WaitMode::spin}) {
        tb->set_wait_mode(mode);
        ASSERT_EQ(tb->wait_mode(), mode);
        const char* name = mode == WaitMode::spin ? "spin" : "sleep";
        for (MonoNs wait : {0 * kMs, 1 * kMs, 2 * kMs, 5 * kMs, 10 * kMs, 20 * kMs}) {
            for (int rep = 0; rep < 3; ++rep, ++n) {
                const long v0 = voluntary_switches();
                const MonoNs deadline = vdc::rt::now_ns() + wait;
                ASSERT_EQ(tb->receive(buf, deadline, rx), Status::timed_out) << name;
                const MonoNs now = vdc::rt::now_ns();
                const long slept = voluntary_switches() - v0;
                // Same tolerance as DeadlinesFireOnTimeNeverEarly (kLateTolerance): a spinning
                // thread is late only when preempted, which the same scheduling noise bounds.
                EXPECT_GE(now, deadline) << name << ": returned " << (deadline - now) << " ns early";
                EXPECT_LE(now - deadline, kLateTolerance) << name << ", wait " << wait << " ns";
                // The spin polls without ever blocking (preemption is an involuntary switch and
                // does not count); the sleeping wait blocks in ppoll, which shows the count works.
                if (mode == WaitMode::spin) {
                    EXPECT_EQ(slept, 0) << "spin slept, wait " << wait << " ns";
                } else if (wait > 0) {
                    EXPECT_GE(slept, 1) << "sleep mode did not block, wait " << wait << " ns";
                }
            }
        }
    }
    EXPECT_EQ(tb->counters().timed_out, static_cast<std::uint64_t>(n));
}

TEST_P(VethRx, SpinReturnsAFrameThatArrivesDuringTheSpin) {
    auto ta = open_in(*a_, "bus0");
    auto tb = open_in(*b_, "bus0", rx_cfg());
    tb->set_wait_mode(WaitMode::spin);
    std::array<std::uint8_t, 1500> buf{};
    Received rx;
    constexpr std::uint32_t kRounds = 10;  // > 8: the ring wraps
    for (std::uint32_t r = 0; r < kRounds; ++r) {
        const auto f = frame(r, length_of(r));
        std::atomic<MonoNs> t_sent{0};
        const MonoNs t_call = vdc::rt::now_ns();
        // Only this thread uses `ta` until the join. 10 ms: the frame leaves well after the
        // spin has begun (the spin itself starts within microseconds of t_call).
        std::thread sender([&] {
            usleep(10000);
            t_sent.store(vdc::rt::now_ns());
            if (ta->send(Address{kGroup, 0}, f) != Status::ok) t_sent.store(-1);
        });
        const long v0 = voluntary_switches();
        const Status st = tb->receive(buf, t_call + 500 * kMs, rx);
        const MonoNs t_ret = vdc::rt::now_ns();
        const long slept = voluntary_switches() - v0;
        sender.join();
        ASSERT_GT(t_sent.load(), 0) << "send failed";
        ASSERT_EQ(st, Status::ok) << "round " << r;
        ASSERT_TRUE(same_frame(f, buf, rx)) << "round " << r;
        EXPECT_EQ(rx.source.mac, mac(1));
        EXPECT_EQ(slept, 0) << "the spin blocked";
        EXPECT_GE(t_ret, t_sent.load());
        // Returned soon after the frame left (a veth hop is tens of microseconds); the bound is
        // kLateTolerance, the scheduling noise allowed for deadlines, not the 500 ms deadline.
        EXPECT_LE(t_ret - t_sent.load(), kLateTolerance) << "round " << r;
    }
    // A frame already queued is returned even though the deadline has passed.
    const auto late = frame(99, 46);
    ASSERT_EQ(ta->send(Address{kGroup, 0}, late), Status::ok);
    usleep(20000);
    ASSERT_EQ(tb->receive(buf, vdc::rt::now_ns() - 1, rx), Status::ok);
    EXPECT_TRUE(same_frame(late, buf, rx));
    const Counters c = tb->counters();
    EXPECT_EQ(c.received, kRounds + 1);
    EXPECT_EQ(c.timed_out, 0u);
}

TEST_F(VethRing, BurstPastTheRingIsDroppedCountedAndTheRingStaysInStep) {
    auto ta = open_in(*a_, "bus0");
    auto tb = open_in(*b_, "bus0", ring_cfg());
    std::array<std::uint8_t, 1500> buf{};
    Received rx;
    std::uint32_t seq = 0;
    auto send_n = [&](int n) {
        PinToThisCpu pin;
        for (int i = 0; i < n; ++i, ++seq) ASSERT_EQ(ta->send(Address{kGroup, 0}, frame(seq, 46)), Status::ok);
    };
    auto expect_seqs = [&](std::uint32_t first, std::uint32_t count) {
        for (std::uint32_t s = first; s < first + count; ++s) {
            ASSERT_EQ(tb->receive(buf, vdc::rt::now_ns() + 500 * kMs, rx), Status::ok) << "want seq " << s;
            ASSERT_TRUE(same_frame(frame(s, 46), buf, rx));
        }
    };
    // 1. 32 frames, none read: the ring keeps the first 8, the kernel drops and counts 24.
    ASSERT_NO_FATAL_FAILURE(send_n(32));
    EXPECT_TRUE(wait_for_overflows(*tb, 24)) << "drops counted: " << tb->counters().rx_queue_overflows;
    ASSERT_NO_FATAL_FAILURE(expect_seqs(0, kRing));
    EXPECT_EQ(tb->receive(buf, vdc::rt::now_ns() + kSilence, rx), Status::timed_out);
    Counters c = tb->counters();
    EXPECT_EQ(c.received, 8u);
    EXPECT_EQ(c.rx_queue_overflows, 24u);
    EXPECT_EQ(c.received + c.rx_queue_overflows, 32u) << "every sent frame is received or counted";
    // 2. Overflow with the ring partly read: fill it (32..39, 40 dropped), read 3 (slots 0..2
    // free), send 8: 41..43 go to slots 0..2, 44..48 are dropped. Reading on must give 35..39
    // then 41..43: the kernel's write position and ours agree across the wrap.
    ASSERT_NO_FATAL_FAILURE(send_n(9));
    EXPECT_TRUE(wait_for_overflows(*tb, 25));
    ASSERT_NO_FATAL_FAILURE(expect_seqs(32, 3));
    ASSERT_NO_FATAL_FAILURE(send_n(8));
    EXPECT_TRUE(wait_for_overflows(*tb, 30));
    ASSERT_NO_FATAL_FAILURE(expect_seqs(35, 5));
    ASSERT_NO_FATAL_FAILURE(expect_seqs(41, 3));
    EXPECT_EQ(tb->receive(buf, vdc::rt::now_ns() + kSilence, rx), Status::timed_out);
    // 3. drain() of a full ring (49..56 kept, 57..60 dropped) empties it.
    ASSERT_NO_FATAL_FAILURE(send_n(12));
    EXPECT_TRUE(wait_for_overflows(*tb, 34));
    EXPECT_EQ(tb->drain(), 8u);
    EXPECT_EQ(tb->receive(buf, vdc::rt::now_ns() + kSilence, rx), Status::timed_out);
    // 4. Then steady traffic, one at a time past two wraps, arrives whole.
    for (int i = 0; i < 20; ++i) {
        const std::uint32_t s = seq;
        ASSERT_NO_FATAL_FAILURE(send_n(1));
        ASSERT_NO_FATAL_FAILURE(expect_seqs(s, 1));
    }
    c = tb->counters();
    EXPECT_EQ(c.received, 8u + 3 + 5 + 3 + 20);
    EXPECT_EQ(c.rx_queue_overflows, 34u);
    EXPECT_EQ(c.drained, 8u);
    EXPECT_EQ(c.filtered + c.truncated, 0u);
    EXPECT_EQ(ta->counters().sent, seq);
}
