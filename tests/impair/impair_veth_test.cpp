// vdc-impair on real veth pairs with real raw sockets: the test sends on one pair's end, the
// forwarder sits between the other end and a second pair, the test receives at the far end.
//   tx (X0) = X1 --vdc-impair-- Y0 = Y1 (rx)
// 10000 frames of a test EtherType, each carrying its index three times (a corrupted index is
// out-voted) and its CLOCK_REALTIME send time. Rates are checked within 4 binomial sigma, the
// delay against the median of the kernel's receive time stamps, reproducibility by comparing the
// received sequences of two runs. Root only: fails, not skips, without it.
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <linux/if_packet.h>
#include <net/ethernet.h>
#include <net/if.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "process.hpp"
#include "summary.hpp"
#include "vdcbus/support/percentile.hpp"

namespace {
namespace fs = std::filesystem;
using nlohmann::json;

constexpr std::uint16_t kEtherType = 0x88b6;  // not the bus's: nothing else on the host sends it
constexpr std::size_t kFrameLen = 64;
constexpr int kFrames = 10000;

std::int64_t realtime_ns() {
    timespec t{};
    ::clock_gettime(CLOCK_REALTIME, &t);
    return std::int64_t{t.tv_sec} * 1'000'000'000 + t.tv_nsec;
}

void sh(const std::vector<std::string>& argv) { vdc::hil::run_checked(argv); }

void write_proc(const std::string& path, const std::string& v) {
    std::ofstream f(path);
    f << v;
}

// Two veth pairs named after this test process, removed at the end.
struct Links {
    std::string x0, x1, y0, y1;
    Links() {
        const std::string p = "vit" + std::to_string(::getpid() % 10000000);
        x0 = p + "x0", x1 = p + "x1", y0 = p + "y0", y1 = p + "y1";
        remove();
        sh({"ip", "link", "add", x0, "type", "veth", "peer", "name", x1});
        sh({"ip", "link", "add", y0, "type", "veth", "peer", "name", y1});
        for (const auto& l : {x0, x1, y0, y1}) {
            write_proc("/proc/sys/net/ipv6/conf/" + l + "/disable_ipv6", "1");  // no router solicitations
            sh({"ip", "link", "set", l, "up"});
        }
    }
    ~Links() { remove(); }
    void remove() {
        for (const auto& l : {x0, y0})
            if (fs::exists("/sys/class/net/" + l)) vdc::hil::run_command({"ip", "link", "del", l});
    }
};

class Socket {
public:
    explicit Socket(const std::string& ifname) {
        fd_ = ::socket(AF_PACKET, SOCK_RAW | SOCK_CLOEXEC, htons(kEtherType));
        if (fd_ < 0) throw std::runtime_error("socket: " + std::string(std::strerror(errno)));
        ifreq ifr{};
        std::strncpy(ifr.ifr_name, ifname.c_str(), IFNAMSIZ - 1);
        if (::ioctl(fd_, SIOCGIFINDEX, &ifr) < 0) throw std::runtime_error("no interface " + ifname);
        sockaddr_ll sll{};
        sll.sll_family = AF_PACKET;
        sll.sll_protocol = htons(kEtherType);
        sll.sll_ifindex = ifr.ifr_ifindex;
        if (::bind(fd_, reinterpret_cast<sockaddr*>(&sll), sizeof sll) < 0) throw std::runtime_error("bind");
        const int on = 1, big = 32 << 20;
        ::setsockopt(fd_, SOL_SOCKET, SO_TIMESTAMPNS, &on, sizeof on);
        ::setsockopt(fd_, SOL_SOCKET, SO_RCVBUFFORCE, &big, sizeof big);  // every frame of a run waits here
    }
    ~Socket() { ::close(fd_); }
    bool send(const std::array<std::uint8_t, kFrameLen>& f) { return ::send(fd_, f.data(), f.size(), 0) == kFrameLen; }
    // One frame within timeout_ms, with the kernel's receive time stamp; false on timeout.
    bool receive(std::array<std::uint8_t, kFrameLen>& f, std::int64_t& ts, int timeout_ms) {
        pollfd p{fd_, POLLIN, 0};
        if (::poll(&p, 1, timeout_ms) <= 0) return false;
        iovec iov{f.data(), f.size()};
        alignas(cmsghdr) char control[CMSG_SPACE(sizeof(timespec))];
        msghdr msg{};
        msg.msg_iov = &iov;
        msg.msg_iovlen = 1;
        msg.msg_control = control;
        msg.msg_controllen = sizeof control;
        if (::recvmsg(fd_, &msg, 0) < 0) return false;
        ts = 0;
        for (cmsghdr* c = CMSG_FIRSTHDR(&msg); c; c = CMSG_NXTHDR(&msg, c))
            if (c->cmsg_level == SOL_SOCKET && c->cmsg_type == SCM_TIMESTAMPNS) {
                timespec t{};
                std::memcpy(&t, CMSG_DATA(c), sizeof t);
                ts = std::int64_t{t.tv_sec} * 1'000'000'000 + t.tv_nsec;
            }
        return true;
    }

private:
    int fd_ = -1;
};

// Payload: index three times (bytes 14..25), send time (26..33), then a fixed pattern.
std::array<std::uint8_t, kFrameLen> make_frame(std::uint32_t i, std::int64_t sent_ns) {
    std::array<std::uint8_t, kFrameLen> f{};
    const std::uint8_t dst[6] = {0x02, 0, 0, 0, 0, 0x01}, src[6] = {0x02, 0, 0, 0, 0, 0x02};
    std::memcpy(f.data(), dst, 6);
    std::memcpy(f.data() + 6, src, 6);
    f[12] = kEtherType >> 8;
    f[13] = kEtherType & 0xff;
    for (int c = 0; c < 3; ++c) std::memcpy(f.data() + 14 + 4 * c, &i, 4);
    std::memcpy(f.data() + 26, &sent_ns, 8);
    for (std::size_t b = 34; b < kFrameLen; ++b) f[b] = static_cast<std::uint8_t>(b * 37);
    return f;
}

struct Received {
    std::uint32_t index;
    std::int64_t latency_ns;  // its kernel receive stamp at Y1 - the one at X1: the time in the forwarder
    int flipped_bits;         // against the frame as sent
};

struct Result {
    std::vector<Received> frames;
    json report;
};

// Runs vdc-impair X1 <-> Y0 with `spec` and `seed`, sends `frames` frames on X0 `spacing_ns`
// apart, collects what arrives on Y1.
Result run(const Links& l, const std::string& spec, std::uint64_t seed, const std::string& tag, int frames = kFrames,
           std::int64_t spacing_ns = 25'000) {
    const std::string dir = (fs::temp_directory_path() / ("vdc-impair-test-" + std::to_string(::getpid()))).string();
    fs::create_directories(dir);
    const std::string json_path = dir + "/" + tag + ".json";
    std::vector<std::string> argv{VDC_IMPAIR_BIN, "--a", l.x1, "--b", l.y0, "--seed", std::to_string(seed),
                                  "--priority", "50", "--queue", "4096", "--json", json_path};
    if (!spec.empty()) argv.insert(argv.end(), {"--a-to-b", spec});
    vdc::hil::Child fw("vdc-impair", argv, dir + "/" + tag + ".out");
    fw.start();
    for (int i = 0; i < 500; ++i) {
        std::ifstream log(fw.log_path());
        std::string all((std::istreambuf_iterator<char>(log)), std::istreambuf_iterator<char>());
        if (all.find("forwarding ") != std::string::npos) break;
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    // `in` sees each frame as it reaches the forwarder's side, with the kernel's stamp of that.
    Socket tx(l.x0), in(l.x1), rx(l.y1);
    std::int64_t next = realtime_ns();
    for (int i = 0; i < frames; ++i) {
        next += spacing_ns;
        while (realtime_ns() < next) {
        }
        EXPECT_TRUE(tx.send(make_frame(static_cast<std::uint32_t>(i), realtime_ns())));
    }
    Result r;
    std::array<std::uint8_t, kFrameLen> f{};
    std::int64_t ts = 0;
    std::vector<std::int64_t> arrived(kFrames, 0);
    while (in.receive(f, ts, 200)) {
        std::uint32_t i = 0;
        std::memcpy(&i, f.data() + 14, 4);
        if (i < arrived.size()) arrived[i] = ts;
    }
    while (rx.receive(f, ts, 200)) {
        std::uint32_t v[3];
        for (int c = 0; c < 3; ++c) std::memcpy(&v[c], f.data() + 14 + 4 * c, 4);
        const std::uint32_t index = v[0] == v[1] || v[0] == v[2] ? v[0] : v[1];  // one flip out-voted
        std::int64_t sent = 0;
        std::memcpy(&sent, f.data() + 26, 8);
        const auto ref = make_frame(index, sent);
        int bits = 0;
        for (std::size_t b = 0; b < kFrameLen; ++b) bits += __builtin_popcount(static_cast<unsigned>(f[b] ^ ref[b]));
        EXPECT_LT(index, arrived.size());
        r.frames.push_back({index, index < arrived.size() ? ts - arrived[index] : 0, bits});
    }
    fw.signal(SIGTERM);
    const auto st = fw.stop(std::chrono::milliseconds(3000));
    EXPECT_TRUE(st.ok()) << st.text() << ": " << fw.log_tail(10);
    r.report = vdc::hil::read_json_file(json_path);
    EXPECT_TRUE(r.report.is_object()) << fw.log_tail(10);
    return r;
}

// 4 binomial sigma: with a correct forwarder about 1 run in 16000 fails by chance.
void expect_binomial(double count, double n, double p, const char* what) {
    const double sigma = std::sqrt(n * p * (1 - p));
    EXPECT_NEAR(count, n * p, 4 * sigma) << what << " of " << n;
}

std::uint64_t counter(const Result& r, const char* name) {
    return r.report["a_to_b"]["counters"][name].get<std::uint64_t>();
}

class ImpairVeth : public ::testing::Test {
protected:
    void SetUp() override {
        if (::geteuid() != 0) GTEST_FAIL() << "needs root (veth, AF_PACKET); run as root";
        links_ = std::make_unique<Links>();
    }
    void TearDown() override { links_.reset(); }
    std::unique_ptr<Links> links_;
};

TEST_F(ImpairVeth, PassThroughDeliversEveryFrameUnchangedAndInOrder) {
    const Result r = run(*links_, "", 1, "none");
    ASSERT_EQ(r.frames.size(), static_cast<std::size_t>(kFrames));
    for (std::size_t i = 0; i < r.frames.size(); ++i) {
        EXPECT_EQ(r.frames[i].index, i);
        EXPECT_EQ(r.frames[i].flipped_bits, 0);
    }
    EXPECT_GE(counter(r, "received"), static_cast<std::uint64_t>(kFrames));
    EXPECT_EQ(counter(r, "forwarded"), counter(r, "received"));
    std::vector<double> lat;
    for (const auto& f : r.frames) lat.push_back(static_cast<double>(f.latency_ns) / 1e3);
    std::cout << "pass-through, time in the forwarder: p50 " << vdc::support::percentile(lat, 50) << " us, p99 "
              << vdc::support::percentile(lat, 99) << " us\n";
}

TEST_F(ImpairVeth, DropsDuplicatesAndCorruptsAtTheConfiguredRates) {
    const Result r = run(*links_, "drop=5%,dup=2%,corrupt=3%", 7, "rates");
    std::map<std::uint32_t, int> copies;
    std::size_t corrupted = 0;
    for (const auto& f : r.frames) {
        ++copies[f.index];
        EXPECT_LE(f.flipped_bits, 1) << "frame " << f.index;
        corrupted += f.flipped_bits == 1 ? 1 : 0;
    }
    const double dropped = kFrames - static_cast<double>(copies.size());
    std::size_t doubled = 0;
    for (const auto& [i, n] : copies) {
        EXPECT_LE(n, 2) << i;
        doubled += n == 2 ? 1 : 0;
    }
    expect_binomial(dropped, kFrames, 0.05, "dropped");
    const double kept = kFrames - dropped;
    expect_binomial(static_cast<double>(doubled), kept, 0.02, "duplicated");
    // A corrupted original's copy is corrupted too (the bit is flipped before the copy).
    expect_binomial(static_cast<double>(corrupted), kept * 1.02, 0.03, "corrupted");
    // What the wire shows is what the forwarder counted.
    EXPECT_EQ(counter(r, "dropped"), static_cast<std::uint64_t>(dropped));
    EXPECT_EQ(counter(r, "duplicated"), doubled);
    EXPECT_EQ(counter(r, "forwarded"), r.frames.size());
    EXPECT_EQ(counter(r, "queue_full"), 0u);
}

// 100 µs apart (10 times the bus's frame rate on one link at 1 kHz): a delayed frame costs the
// forwarder two wake-ups (its arrival, its release), and at 25 µs apart on this loaded 2-CPU VM
// that was once more than it kept up with (the median 460 µs late).
TEST_F(ImpairVeth, DelaysByTheConfiguredAmount) {
    constexpr int n = 5000;
    const Result base = run(*links_, "", 1, "base", n, 100'000);
    const Result d = run(*links_, "delay=200us,jitter=100us", 3, "delay", n, 100'000);
    ASSERT_EQ(base.frames.size(), static_cast<std::size_t>(n));
    ASSERT_EQ(d.frames.size(), static_cast<std::size_t>(n));
    std::vector<double> b, j;
    for (const auto& f : base.frames) b.push_back(static_cast<double>(f.latency_ns) / 1e3);
    for (const auto& f : d.frames) j.push_back(static_cast<double>(f.latency_ns) / 1e3);
    const double b50 = vdc::support::percentile(b, 50), d50 = vdc::support::percentile(j, 50);
    const double d25 = vdc::support::percentile(j, 25), d75 = vdc::support::percentile(j, 75);
    std::cout << "time in the forwarder: pass-through p50 " << b50 << " us; delay=200us,jitter=100us p25/p50/p75 " << d25
              << "/" << d50 << "/" << d75 << " us, min " << vdc::support::percentile(j, 0) << " us\n";
    // No frame leaves before its draw, delay - jitter after the kernel took it (1 µs: the
    // forwarder converts the kernel's CLOCK_REALTIME stamp to its monotonic clock).
    EXPECT_GE(vdc::support::percentile(j, 0), 100.0 - 1.0);
    // The median draw is the delay; the forwarder's wake-up at the release time comes on top
    // (a timer wake-up of a SCHED_FIFO thread: p50 20 µs, p99 50 µs measured on this 2-CPU VM
    // with both CPUs busy compiling): 100 µs of room above, none below.
    EXPECT_GE(d50, 200.0 - 1.0);
    EXPECT_LE(d50, 200.0 + 100.0);
    // U(100, 300) µs: its quartiles are 150 and 250, 100 µs apart; the wake-up's spread widens
    // or narrows that by its own (tens of µs).
    EXPECT_NEAR(d75 - d25, 100.0, 40.0);
    EXPECT_EQ(counter(d, "delayed"), counter(d, "received"));
}

TEST_F(ImpairVeth, TheSameSeedGivesTheSamePattern) {
    const std::string spec = "drop=10%,dup=3%,reorder=3%";
    const Result a = run(*links_, spec, 21, "seed21a"), b = run(*links_, spec, 21, "seed21b"),
                 c = run(*links_, spec, 22, "seed22");
    auto order = [](const Result& r) {
        std::vector<std::uint32_t> v;
        for (const auto& f : r.frames) v.push_back(f.index);
        return v;
    };
    EXPECT_GT(counter(a, "reordered"), 0u);
    EXPECT_EQ(order(a), order(b));
    EXPECT_NE(order(a), order(c));
    for (const char* k : {"dropped", "duplicated", "reordered"}) EXPECT_EQ(counter(a, k), counter(b, k)) << k;
}

}  // namespace
