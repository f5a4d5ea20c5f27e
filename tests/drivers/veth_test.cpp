// EthTransport on real kernel parts (label veth, needs root): a veth pair between two network
// namespaces, and a Linux bridge joining one master and three modules in their own namespaces.
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <linux/if_packet.h>
#include <netinet/in.h>
#include <net/ethernet.h>
#include <net/if.h>
#include <sys/socket.h>
#include <unistd.h>

#include <array>
#include <cstring>
#include <memory>

#include "netns.hpp"
#include "vdcbus/drivers/eth_transport.hpp"

using namespace vdc::drv;
using vdc::test::NetNs;

namespace {
constexpr MonoNs kMs = 1'000'000;
// Deadline tolerance: never early (the contract); late by at most 20 ms. MACHINE.md: HZ=250
// (4 ms ticks), PREEMPT_DYNAMIC not RT, cyclictest max "several ms" on this shared 2-core VM.
// 20 ms = five ticks: generous for scheduling noise, small against a missed wake-up or a
// relative/absolute deadline mix-up (which would be off by the whole wait or never return).
constexpr MonoNs kLateTolerance = 20 * kMs;
// How long "nothing arrives" is awaited: a veth/bridge hop takes tens of microseconds
// (MACHINE.md: median 25 us round trip), so 50 ms is three orders of magnitude of margin.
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
        const MonoNs t_send = monotonic_now();
        ASSERT_EQ(ta->send(Address{kGroup, 0}, req), Status::ok);
        ASSERT_EQ(tb->receive(buf, monotonic_now() + 500 * kMs, rx), Status::ok);
        ASSERT_EQ(rx.length, req.size());
        EXPECT_EQ(std::memcmp(buf.data(), req.data(), req.size()), 0);
        EXPECT_EQ(rx.source.mac, mac(1));
        EXPECT_EQ(rx.destination.mac, kGroup);
        // The kernel stamps arrival after our send and before we read it (1 ms slack for the
        // realtime->monotonic mapping, two clock reads apart).
        EXPECT_GE(rx.kernel_monotonic_ns, t_send - kMs);
        EXPECT_LE(rx.kernel_monotonic_ns, monotonic_now() + kMs);
        EXPECT_GT(rx.kernel_realtime_ns, 0);
        const auto rep = payload(static_cast<std::uint8_t>(200 - r));
        ASSERT_EQ(tb->send(Address{ta->mac(), 0}, rep), Status::ok);
        ASSERT_EQ(ta->receive(buf, monotonic_now() + 500 * kMs, rx), Status::ok);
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
            const MonoNs deadline = monotonic_now() + wait;
            ASSERT_EQ(tb->receive(buf, deadline, rx), Status::timed_out);
            const MonoNs now = monotonic_now();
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
    ASSERT_EQ(tb->receive(buf, monotonic_now() + 500 * kMs, rx), Status::ok);
    EXPECT_EQ(std::memcmp(buf.data(), ours.data(), ours.size()), 0);
    EXPECT_EQ(rx.source.mac, mac(1));
    EXPECT_EQ(tb->receive(buf, monotonic_now() + kSilence, rx), Status::timed_out);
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
    while (tb->receive(buf, monotonic_now() + kSilence, rx) == Status::ok) {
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
    ASSERT_EQ(tb->receive(small, monotonic_now() + 500 * kMs, rx), Status::truncated);
    EXPECT_EQ(rx.length, 8u);
    EXPECT_EQ(rx.wire_length, 300u);
    EXPECT_EQ(small[7], 77);
    for (int i = 0; i < 5; ++i) ASSERT_EQ(ta->send(Address{kGroup, 0}, big), Status::ok);
    // Veth delivers through the backlog softirq; give it a moment so all five are queued.
    usleep(20000);
    EXPECT_EQ(tb->drain(), 5u);
    EXPECT_EQ(tb->receive(small, monotonic_now() + kSilence, rx), Status::timed_out);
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
            ASSERT_EQ(t_[m]->receive(buf, monotonic_now() + 500 * kMs, rx), Status::ok) << "module " << m;
            EXPECT_EQ(std::memcmp(buf.data(), req.data(), req.size()), 0);
            EXPECT_EQ(rx.source.mac, master.mac());
            const auto rep = payload(static_cast<std::uint8_t>(100 + m));
            ASSERT_EQ(t_[m]->send(Address{master.mac(), 0}, rep), Status::ok);
        }
        bool seen[kModules + 1] = {};
        for (int k = 0; k < kModules; ++k) {
            ASSERT_EQ(master.receive(buf, monotonic_now() + 500 * kMs, rx), Status::ok);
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
        EXPECT_EQ(t_[m]->receive(buf, monotonic_now() + kSilence, rx), Status::timed_out) << "module " << m;
        const Counters c = t_[m]->counters();
        EXPECT_EQ(c.received, static_cast<std::uint64_t>(rounds)) << "module " << m;
        EXPECT_EQ(c.sent, static_cast<std::uint64_t>(rounds));
        EXPECT_EQ(c.rx_queue_overflows, 0u);
    }
    EXPECT_EQ(master.receive(buf, monotonic_now() + kSilence, rx), Status::timed_out);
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
        EXPECT_EQ(t_[m]->receive(buf, monotonic_now() + kSilence, rx), Status::timed_out);
        EXPECT_EQ(t_[m]->counters().received, 0u);
        EXPECT_EQ(t_[m]->counters().filtered, 1u) << "module " << m;
    }
}
