// CanTransport on vcan (label can). Run by tools/uml/run-can-tests.sh: natively where the host
// kernel has vcan, else inside User-Mode Linux. Interfaces come from the environment:
// VDC_CAN_FD_IF (mtu 72) and VDC_CAN_CLASSIC_IF (mtu 16).
#include <gtest/gtest.h>
#include <linux/can.h>
#include <linux/can/error.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "command_output.hpp"
#include "vdcbus/drivers/can_bitrate.hpp"
#include "vdcbus/drivers/can_message_transport.hpp"
#include "vdcbus/drivers/can_transport.hpp"
#include "vdcbus/protocol/cyclic.hpp"
#include "vdcbus/protocol/can.hpp"

using namespace vdc::drv;

namespace {
constexpr MonoNs kMs = 1'000'000;
// vcan delivers within the sending syscall (a softirq on the same CPU): 50 ms of silence is
// orders of magnitude beyond any delivery delay, even inside UML.
constexpr MonoNs kSilence = 50 * kMs;

std::string env_or(const char* name, const char* dflt) {
    const char* v = std::getenv(name);
    return v && *v ? v : dflt;
}
const std::string kFdIf = env_or("VDC_CAN_FD_IF", "vcan0");
const std::string kClassicIf = env_or("VDC_CAN_CLASSIC_IF", "vcan1");

CanConfig fd_cfg(std::vector<CanFilter> filters = {}) {
    CanConfig c;
    c.interface = kFdIf;
    c.fd = true;
    c.filters = std::move(filters);
    return c;
}
CanConfig classic_cfg(std::vector<CanFilter> filters = {}) {
    CanConfig c;
    c.interface = kClassicIf;
    c.fd = false;
    c.filters = std::move(filters);
    return c;
}
}  // namespace

TEST(CanTransport, FdFramesRoundTripWithPaddingToValidLengths) {
    CanTransport tx(fd_cfg()), rx(fd_cfg());
    EXPECT_EQ(tx.mtu(), 72);
    EXPECT_EQ(tx.max_payload(), 64u);
    std::array<std::uint8_t, 64> buf{};
    Received r;
    // (sent length, length on the wire: padded to 12/16/20/24/32/48/64 above 8)
    const std::pair<std::size_t, std::size_t> cases[] = {{0, 0}, {1, 1}, {8, 8}, {9, 12}, {13, 16},
                                                         {20, 20}, {33, 48}, {57, 64}, {64, 64}};
    for (auto [n, wire] : cases) {
        std::array<std::uint8_t, 64> p{};
        for (std::size_t i = 0; i < n; ++i) p[i] = static_cast<std::uint8_t>(0xA0 + i);
        ASSERT_EQ(tx.send(Address{{}, 0x123}, std::span(p.data(), n)), Status::ok);
        buf.fill(0xEE);
        ASSERT_EQ(rx.receive(buf, vdc::rt::now_ns() + 500 * kMs, r), Status::ok) << "length " << n;
        EXPECT_EQ(r.length, wire);
        EXPECT_EQ(r.source.can_id, 0x123u);
        EXPECT_EQ(std::memcmp(buf.data(), p.data(), n), 0);
        for (std::size_t i = n; i < wire; ++i) EXPECT_EQ(buf[i], 0) << "padding byte " << i;
        EXPECT_GT(r.kernel_realtime_ns, 0);
    }
    // 29-bit identifier.
    const std::uint8_t d[3] = {1, 2, 3};
    ASSERT_EQ(tx.send(Address{{}, 0x1234567 | CAN_EFF_FLAG}, d), Status::ok);
    ASSERT_EQ(rx.receive(buf, vdc::rt::now_ns() + 500 * kMs, r), Status::ok);
    EXPECT_EQ(r.source.can_id, 0x1234567u | CAN_EFF_FLAG);
    std::array<std::uint8_t, 65> too_big{};
    EXPECT_EQ(tx.send(Address{{}, 0x123}, too_big), Status::too_large);
    const std::size_t n_cases = std::size(cases) + 1;
    EXPECT_EQ(tx.counters().sent, n_cases);
    EXPECT_EQ(tx.counters().send_errors, 1u);
    EXPECT_EQ(rx.counters().received, n_cases);
    // The sender does not hear itself (CAN_RAW_RECV_OWN_MSGS stays off).
    EXPECT_EQ(tx.receive(buf, vdc::rt::now_ns() + kSilence, r), Status::timed_out);
}

TEST(CanTransport, ClassicFramesRoundTrip) {
    CanTransport tx(classic_cfg()), rx(classic_cfg());
    EXPECT_EQ(tx.mtu(), 16);
    EXPECT_EQ(tx.max_payload(), 8u);
    std::array<std::uint8_t, 8> buf{};
    Received r;
    for (std::size_t n = 0; n <= 8; ++n) {
        std::array<std::uint8_t, 8> p{};
        for (std::size_t i = 0; i < n; ++i) p[i] = static_cast<std::uint8_t>(n * 16 + i);
        ASSERT_EQ(tx.send(Address{{}, static_cast<std::uint32_t>(0x700 + n)}, std::span(p.data(), n)), Status::ok);
        ASSERT_EQ(rx.receive(buf, vdc::rt::now_ns() + 500 * kMs, r), Status::ok);
        EXPECT_EQ(r.length, n);
        EXPECT_EQ(r.source.can_id, 0x700 + n);
        EXPECT_EQ(std::memcmp(buf.data(), p.data(), n), 0);
    }
    std::array<std::uint8_t, 9> nine{};
    EXPECT_EQ(tx.send(Address{{}, 0x100}, nine), Status::too_large);
}

TEST(CanTransport, ClassicSocketOnFdBusDoesNotSeeFdFrames) {
    CanTransport fd_tx(fd_cfg());
    CanConfig c = classic_cfg();
    c.interface = kFdIf;  // a classic socket may sit on an FD interface
    CanTransport classic_rx(c);
    std::array<std::uint8_t, 8> buf{};
    Received r;
    std::array<std::uint8_t, 20> big{};
    ASSERT_EQ(fd_tx.send(Address{{}, 0x10}, big), Status::ok);
    EXPECT_EQ(classic_rx.receive(buf, vdc::rt::now_ns() + kSilence, r), Status::timed_out);
}

TEST(CanTransport, FiltersPassOnlyTheRequestedIdentifiers) {
    // Two ranges: 0x100..0x10F and exactly 0x321.
    CanTransport rx(fd_cfg({{0x100, 0x7F0}, {0x321, 0x7FF}}));
    CanTransport tx(fd_cfg());
    const std::uint8_t d[2] = {0, 0};
    const std::uint32_t ids[] = {0x105, 0x205, 0x10F, 0x320, 0x321, 0x105 | CAN_EFF_FLAG, 0x110};
    for (std::uint32_t id : ids) ASSERT_EQ(tx.send(Address{{}, id}, d), Status::ok);
    std::array<std::uint8_t, 64> buf{};
    Received r;
    for (std::uint32_t want : {0x105u, 0x10Fu, 0x321u}) {
        ASSERT_EQ(rx.receive(buf, vdc::rt::now_ns() + 500 * kMs, r), Status::ok);
        EXPECT_EQ(r.source.can_id, want);
    }
    EXPECT_EQ(rx.receive(buf, vdc::rt::now_ns() + kSilence, r), Status::timed_out);
    EXPECT_EQ(rx.counters().received, 3u);
}

TEST(CanTransport, DeadlineNeverEarly) {
    CanTransport rx(classic_cfg());
    std::array<std::uint8_t, 8> buf{};
    Received r;
    for (MonoNs wait : {1 * kMs, 5 * kMs, 10 * kMs}) {
        const MonoNs deadline = vdc::rt::now_ns() + wait;
        ASSERT_EQ(rx.receive(buf, deadline, r), Status::timed_out);
        EXPECT_GE(vdc::rt::now_ns(), deadline);
    }
    EXPECT_EQ(rx.counters().timed_out, 3u);
}

TEST(CanTransport, ErrorFramesAreCountedAndClassified) {
    CanTransport rx(classic_cfg());
    // Inject an error frame as a controller driver would report bus-off (vcan forwards frames
    // with CAN_ERR_FLAG to sockets whose CAN_RAW_ERR_FILTER matches the class).
    const int s = ::socket(AF_CAN, SOCK_RAW, CAN_RAW);
    ASSERT_GE(s, 0);
    sockaddr_can a{};
    a.can_family = AF_CAN;
    a.can_ifindex = static_cast<int>(if_nametoindex(kClassicIf.c_str()));
    ASSERT_EQ(::bind(s, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
    can_frame ef{};
    ef.can_id = CAN_ERR_FLAG | CAN_ERR_BUSOFF | CAN_ERR_CRTL;
    ef.len = CAN_ERR_DLC;
    ef.data[1] = CAN_ERR_CRTL_TX_PASSIVE;
    ASSERT_EQ(::write(s, &ef, sizeof ef), static_cast<ssize_t>(sizeof ef));
    can_frame ok{};
    ok.can_id = 0x42;
    ok.len = 1;
    ASSERT_EQ(::write(s, &ok, sizeof ok), static_cast<ssize_t>(sizeof ok));
    ::close(s);
    std::array<std::uint8_t, 8> buf{};
    Received r;
    // The error frame is not returned as data; the data frame after it is.
    ASSERT_EQ(rx.receive(buf, vdc::rt::now_ns() + 500 * kMs, r), Status::ok);
    EXPECT_EQ(r.source.can_id, 0x42u);
    const CanBusErrors& e = rx.bus_errors();
    EXPECT_EQ(e.error_frames, 1u);
    EXPECT_EQ(e.last_class, static_cast<std::uint32_t>(CAN_ERR_BUSOFF | CAN_ERR_CRTL));
    EXPECT_EQ(e.last_data[1], CAN_ERR_CRTL_TX_PASSIVE);
    EXPECT_EQ(describe_can_error_class(e.last_class), "controller problem, bus-off");
    EXPECT_EQ(rx.counters().received, 1u);
}

TEST(CanTransport, KernelQueueDropsAreCountedFromSoRxqOvfl) {
    CanTransport tx(classic_cfg()), rx(classic_cfg());
    const int small = 1;  // clamped by the kernel to its minimum: a few dozen frames
    ASSERT_EQ(setsockopt(rx.fd(), SOL_SOCKET, SO_RCVBUF, &small, sizeof small), 0);
    const std::uint8_t d[8] = {};
    constexpr int n = 500;
    for (int i = 0; i < n; ++i) ASSERT_EQ(tx.send(Address{{}, 0x200}, d), Status::ok);
    std::array<std::uint8_t, 8> buf{};
    Received r;
    while (rx.receive(buf, vdc::rt::now_ns() + kSilence, r) == Status::ok) {
    }
    // SO_RXQ_OVFL reports the socket's drop count with each queued frame, so drops after the
    // last queued frame show up with the next one: send one more.
    ASSERT_EQ(tx.send(Address{{}, 0x200}, d), Status::ok);
    ASSERT_EQ(rx.receive(buf, vdc::rt::now_ns() + 500 * kMs, r), Status::ok);
    const Counters c = rx.counters();
    EXPECT_GT(c.rx_queue_overflows, 0u);
    EXPECT_EQ(c.received + c.rx_queue_overflows, static_cast<std::uint64_t>(n + 1));
}

TEST(CanTransport, DrainDiscardsQueuedFrames) {
    CanTransport tx(classic_cfg()), rx(classic_cfg());
    const std::uint8_t d[1] = {7};
    for (int i = 0; i < 5; ++i) ASSERT_EQ(tx.send(Address{{}, 0x300}, d), Status::ok);
    EXPECT_EQ(rx.drain(), 5u);
    std::array<std::uint8_t, 8> buf{};
    Received r;
    EXPECT_EQ(rx.receive(buf, vdc::rt::now_ns() + kSilence, r), Status::timed_out);
}

TEST(CanTransportErrors, FdOnClassicInterfaceSaysSetMtu72) {
    CanConfig c = fd_cfg();
    c.interface = kClassicIf;
    try {
        CanTransport t(c);
        FAIL() << "FD socket opened on an mtu-16 interface";
    } catch (const TransportError& e) {
        EXPECT_EQ(e.kind(), TransportError::Kind::not_fd_capable);
        const std::string w = e.what();
        EXPECT_NE(w.find("mtu 16"), std::string::npos) << w;
        EXPECT_NE(w.find("ip link set " + kClassicIf + " mtu 72"), std::string::npos) << w;
    }
}

TEST(CanTransportErrors, MissingOrNonCanInterface) {
    CanConfig c = fd_cfg();
    c.interface = "vcan-nosuch";
    try {
        CanTransport t(c);
        FAIL();
    } catch (const TransportError& e) {
        EXPECT_EQ(e.kind(), TransportError::Kind::no_such_interface);
        EXPECT_NE(std::string(e.what()).find("'vcan-nosuch'"), std::string::npos) << e.what();
    }
    c.interface = "lo";
    try {
        CanTransport t(c);
        FAIL();
    } catch (const TransportError& e) {
        EXPECT_EQ(e.kind(), TransportError::Kind::not_a_can_interface) << e.what();
    }
}

// ---- With the protocol's identifier scheme and segmentation (protocol/.../can.hpp) --------
namespace {
namespace proto = vdc::proto;

std::vector<CanFilter> to_driver(std::span<const proto::CanFilter> fs) {
    std::vector<CanFilter> out;
    for (const auto& f : fs) out.push_back(CanFilter{f.id, f.mask});
    return out;
}

std::vector<std::uint8_t> message_of(std::uint8_t node, std::size_t n) {
    std::vector<std::uint8_t> m(n);
    for (std::size_t i = 0; i < n; ++i) m[i] = static_cast<std::uint8_t>(node * 31 + i * 7);
    return m;
}

// Three modules each send one long message (several segments) to the master; their frames
// interleave on the bus segment by segment. The master reassembles all three intact.
void interleaved_reassembly(bool fd) {
    const proto::CanMode mode = fd ? proto::CanMode::fd : proto::CanMode::classic;
    CanConfig mc = fd ? fd_cfg() : classic_cfg();
    const auto master_filters = proto::can_filters_for_master();
    mc.filters = to_driver(master_filters);
    CanTransport master(mc);

    constexpr std::uint8_t nodes[] = {1, 2, 3};
    const std::size_t lengths[] = {200, 131, 260};  // several segments each, different counts
    std::vector<std::unique_ptr<CanTransport>> modules;
    std::vector<std::vector<std::uint8_t>> msgs;
    std::vector<std::vector<proto::CanFrame>> frames;
    for (std::size_t k = 0; k < std::size(nodes); ++k) {
        modules.push_back(std::make_unique<CanTransport>(fd ? fd_cfg() : classic_cfg()));
        msgs.push_back(message_of(nodes[k], lengths[k]));
        frames.emplace_back(proto::kMaxSegments);
        const auto enc = proto::can_segment(msgs[k], proto::can_id(proto::CanFunction::c_reply, nodes[k]), mode,
                                            frames.back());
        ASSERT_EQ(enc.error, proto::Error::ok);
        frames.back().resize(enc.length);
        ASSERT_GT(enc.length, 2u);
    }
    // Round-robin: segment 0 of every module, then segment 1, ...
    std::size_t sent = 0;
    for (std::size_t seg = 0;; ++seg) {
        bool any = false;
        for (std::size_t k = 0; k < modules.size(); ++k) {
            if (seg >= frames[k].size()) continue;
            const proto::CanFrame& f = frames[k][seg];
            ASSERT_EQ(modules[k]->send(Address{{}, f.id}, std::span(f.data.data(), f.len)), Status::ok);
            ++sent;
            any = true;
        }
        if (!any) break;
    }
    proto::CanReassembler reasm;
    std::array<std::uint8_t, 64> buf{};
    Received r;
    bool done[std::size(nodes)] = {};
    for (std::size_t i = 0; i < sent; ++i) {
        ASSERT_EQ(master.receive(buf, vdc::rt::now_ns() + 500 * kMs, r), Status::ok) << "frame " << i;
        proto::CanFrame f;
        f.id = r.source.can_id;
        f.flags = fd ? proto::kCanFlagFd : 0;
        f.len = static_cast<std::uint8_t>(r.length);
        std::memcpy(f.data.data(), buf.data(), r.length);
        const auto res = reasm.push(f);
        ASSERT_NE(res.status, proto::CanReassembler::Status::error) << "frame " << i;
        if (res.status != proto::CanReassembler::Status::complete) continue;
        const std::uint8_t node = proto::can_id_node(res.id);
        const std::size_t k = node - 1;
        ASSERT_LT(k, std::size(nodes));
        EXPECT_FALSE(done[k]);
        done[k] = true;
        // FD pads a frame up to a valid CAN FD length; the padding trails the message (the vdc
        // decoder ignores it like Ethernet padding). Expected size: each frame's length on the
        // wire minus its 1-byte segment header.
        std::size_t expected = 0;
        for (const auto& fr : frames[k]) expected += (fd ? proto::canfd_round_length(fr.len) : fr.len) - 1u;
        EXPECT_EQ(res.message.size(), expected) << "node " << int(node);
        ASSERT_GE(res.message.size(), msgs[k].size());
        EXPECT_EQ(std::memcmp(res.message.data(), msgs[k].data(), msgs[k].size()), 0) << "node " << int(node);
    }
    for (bool d : done) EXPECT_TRUE(d);
    EXPECT_EQ(reasm.messages_completed(), std::size(nodes));
    EXPECT_EQ(reasm.messages_lost(), 0u);
    EXPECT_EQ(master.receive(buf, vdc::rt::now_ns() + kSilence, r), Status::timed_out);
}
}  // namespace

TEST(CanWithProtocol, InterleavedReassemblyFd) { interleaved_reassembly(true); }
TEST(CanWithProtocol, InterleavedReassemblyClassic) { interleaved_reassembly(false); }

TEST(CanWithProtocol, ModuleFiltersPassOnlyItsOwnAndBroadcastIdentifiers) {
    const auto f1 = proto::can_filters_for_module(1);
    CanConfig c = fd_cfg(to_driver(f1));
    CanTransport module1(c);
    CanTransport master(fd_cfg());
    const std::uint8_t d[4] = {1, 2, 3, 4};
    using F = proto::CanFunction;
    // For node 1 (or all nodes): must arrive. For node 2, or master-bound functions: must not.
    const std::uint32_t want[] = {proto::can_id(F::d, 1), proto::can_id(F::b, 1),
                                  proto::can_id(F::state_command, proto::kCanNodeAll)};
    const std::uint32_t not_want[] = {proto::can_id(F::d, 2), proto::can_id(F::b, 3),
                                      proto::can_id(F::c_reply, 1), proto::can_id(F::status_report, 1)};
    for (auto id : not_want) ASSERT_EQ(master.send(Address{{}, id}, d), Status::ok);
    for (auto id : want) ASSERT_EQ(master.send(Address{{}, id}, d), Status::ok);
    std::array<std::uint8_t, 64> buf{};
    Received r;
    for (auto id : want) {
        ASSERT_EQ(module1.receive(buf, vdc::rt::now_ns() + 500 * kMs, r), Status::ok);
        EXPECT_EQ(r.source.can_id, id);
        // Every filter of node 1 accepts it, per the codec's own predicate too.
        bool match = false;
        for (const auto& f : f1) match = match || proto::can_filter_match(f, id);
        EXPECT_TRUE(match);
    }
    EXPECT_EQ(module1.receive(buf, vdc::rt::now_ns() + kSilence, r), Status::timed_out);
}

// Whole vdc messages on the bus (CanMessageTransport over SocketCAN, opened as the programs
// open it: open_can_station, FD or classic as the interface's MTU says, the station's
// filters): the master's broadcast A request reaches three modules through their filters;
// each answers with its A reply, which the master receives through its own filters, named by
// the station (the module's node), decodable, the FD padding ignored. A fourth endpoint
// answering as module 2 on module 3's identifier is dropped.
void messages_over_socketcan(bool fd) {
    const proto::CanMode mode = fd ? proto::CanMode::fd : proto::CanMode::classic;
    const std::string iface = fd ? kFdIf : kClassicIf;
    const auto master_end = open_can_station(iface, kCanMasterStation);
    CanMessageTransport& master = *master_end;
    ASSERT_EQ(master.mode(), mode);
    std::vector<std::unique_ptr<CanMessageTransport>> modules;
    for (std::uint8_t k = 1; k <= 3; ++k) modules.push_back(open_can_station(iface, k));
    const proto::ProtocolConfig cfg;
    std::array<std::uint8_t, 256> tx{};
    const proto::Encoded req = proto::encode_a_request(tx, cfg, {42, 7, proto::kBroadcast}, 1, 3);
    ASSERT_TRUE(req.ok());
    ASSERT_EQ(master.send({}, std::span(tx).first(req.length)), Status::ok);
    std::array<std::uint8_t, 1024> buf{};
    Received r;
    for (std::uint8_t k = 1; k <= 3; ++k) {
        ASSERT_EQ(modules[k - 1]->receive(buf, vdc::rt::now_ns() + 500 * kMs, r), Status::ok) << "module " << int(k);
        EXPECT_EQ(r.source, (Address{{}, kCanMasterStation}));
        EXPECT_EQ(r.destination, (Address{{}, proto::kCanNodeAll}));
        const auto m = proto::decode_message(std::span(buf).first(r.length));
        ASSERT_TRUE(m.ok());
        EXPECT_EQ(m.value.header.cycle, 42u);
        vdc::CommA a;
        a.joint_position = 0.1 * k;
        const proto::Encoded rep = proto::encode_a_reply(tx, cfg, {42, 7, 0}, k, 0, a);
        ASSERT_TRUE(rep.ok());
        ASSERT_EQ(modules[k - 1]->send({}, std::span(tx).first(rep.length)), Status::ok);
    }
    // The liar: an A reply saying address 2, on node 3's identifier.
    CanTransport liar(fd ? fd_cfg() : classic_cfg());
    vdc::CommA a;
    const proto::Encoded lie = proto::encode_a_reply(tx, cfg, {42, 7, 0}, 2, 0, a);
    ASSERT_TRUE(lie.ok());
    std::vector<proto::CanFrame> seg(proto::kMaxSegments);
    const auto e = proto::can_segment(std::span(tx).first(lie.length), proto::can_id(proto::CanFunction::a_reply, 3), mode, seg);
    ASSERT_TRUE(e.ok());
    for (std::size_t i = 0; i < e.length; ++i) ASSERT_EQ(liar.send({{}, seg[i].id}, {seg[i].data.data(), seg[i].len}), Status::ok);

    for (std::uint8_t k = 1; k <= 3; ++k) {
        ASSERT_EQ(master.receive(buf, vdc::rt::now_ns() + 500 * kMs, r), Status::ok) << "reply " << int(k);
        EXPECT_EQ(r.source, (Address{{}, k}));
        const auto d = proto::decode_a_reply(std::span(buf).first(r.length), cfg);
        ASSERT_TRUE(d.ok()) << proto::to_string(d.error);
        EXPECT_EQ(d.value.address, k);
        EXPECT_NEAR(d.value.value.joint_position, 0.1 * k, 1e-3);
    }
    EXPECT_EQ(master.receive(buf, vdc::rt::now_ns() + kSilence, r), Status::timed_out);
    EXPECT_EQ(master.message_counters().messages_received, 3u);
    EXPECT_EQ(master.message_counters().identity_mismatch, 1u);
}

TEST(CanWithProtocol, WholeMessagesOverSocketCanFd) { messages_over_socketcan(true); }
TEST(CanWithProtocol, WholeMessagesOverSocketCanClassic) { messages_over_socketcan(false); }

// A node id outside 1-126 cannot be a station; a vcan has no bit timing for the budget check.
TEST(CanWithProtocol, StationsAndBitRatesOfTheInterface) {
    EXPECT_THROW(open_can_station(kFdIf, 0), TransportError);
    EXPECT_THROW(open_can_station(kFdIf, 127), TransportError);
    EXPECT_FALSE(read_can_bitrates(kFdIf));
    EXPECT_FALSE(read_can_bitrates("lo"));
    EXPECT_FALSE(read_can_bitrates("vdc-no-such-if"));
}

namespace {
std::pair<int, std::string> master_cli(const std::string& args) {
    return vdc::test::command_output(std::string(VDC_MASTER_BIN) + " " + args);
}
}  // namespace

// vdc-master --bus can: the budget check on CAN FD at the given bit rates refuses 6 modules at
// 1 kHz (2163 us of wire for 4 modules already) with exit 2 and the largest count that fits,
// before the bus is opened; a data rate on a classic interface is a usage error; without
// --can-bitrate on a vcan the check is skipped with a warning that says what to give.
TEST(CanWithProtocol, VdcMasterChecksTheCanBudget) {
    const std::string rest = " --robot " + std::string(VDCBUS_SOURCE_DIR) + "/robots/demo6.yaml --duration 1";
    auto [code, out] = master_cli("--bus can:" + kFdIf + " --can-bitrate 1M/5M --rate 1000" + rest);
    EXPECT_EQ(code, 2) << out;
    EXPECT_NE(out.find("the bus cannot carry this cycle: 6 modules at 1000 Hz"), std::string::npos) << out;
    EXPECT_NE(out.find("canfd:1000000/5000000"), std::string::npos) << out;
    std::tie(code, out) = master_cli("--bus can:" + kClassicIf + " --can-bitrate 1M/5M --rate 100" + rest);
    EXPECT_EQ(code, 2) << out;
    EXPECT_NE(out.find("RATE <= 1M for classic CAN"), std::string::npos) << out;
    std::tie(code, out) = master_cli("--bus can:" + kFdIf + " --rate 1000 --discovery-attempts 1" + rest);
    EXPECT_EQ(code, 1) << out;  // no module answers here
    EXPECT_NE(out.find("give --can-bitrate ARB/DATA"), std::string::npos) << out;
}
