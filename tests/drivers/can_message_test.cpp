// CanMessageTransport over an in-process CAN frame bus (every frame reaches every other
// endpoint, as on a CAN bus): whole vdc messages segmented on their protocol identifier and
// reassembled, the identifier as the sender's identity, a lost segment costing its message only.
// The same class over SocketCAN (vcan) is in can_test.cpp.
#include <gtest/gtest.h>

#include <array>
#include <deque>
#include <memory>
#include <vector>

#include "vdcbus/drivers/can_message_transport.hpp"
#include "vdcbus/protocol/cyclic.hpp"
#include "vdcbus/protocol/management.hpp"

using namespace vdc;
using namespace vdc::drv;
namespace p = vdc::proto;

namespace {

struct Frame {
    std::uint32_t id = 0;
    std::vector<std::uint8_t> data;
};

// A CAN bus in memory: a frame sent by one endpoint is queued at every other one. `drop` can
// remove the next frames a given endpoint sends (a lost segment).
struct FrameBus {
    std::vector<std::deque<Frame>> queues;
    explicit FrameBus(std::size_t endpoints) : queues(endpoints) {}
};

class BusEnd final : public Transport {
public:
    BusEnd(FrameBus& bus, std::size_t index, std::size_t max_frame) : bus_(bus), i_(index), max_(max_frame) {}
    std::vector<bool> drop_pattern;  // per frame sent, in order: true = lost on the wire
    Status send(const Address& d, std::span<const std::uint8_t> payload) noexcept override {
        if (payload.size() > max_) return Status::too_large;
        const bool lost = sent_ < drop_pattern.size() && drop_pattern[sent_];
        ++sent_;
        if (lost) return Status::ok;
        for (std::size_t k = 0; k < bus_.queues.size(); ++k)
            if (k != i_) bus_.queues[k].push_back({d.can_id, {payload.begin(), payload.end()}});
        return Status::ok;
    }
    Status receive(std::span<std::uint8_t> b, MonoNs, Received& out) noexcept override { return try_receive(b, out); }
    Status try_receive(std::span<std::uint8_t> b, Received& out) noexcept override {
        auto& q = bus_.queues[i_];
        if (q.empty()) return Status::timed_out;
        const Frame f = q.front();
        q.pop_front();
        out = Received{};
        out.length = std::min(f.data.size(), b.size());
        out.wire_length = f.data.size();
        std::copy_n(f.data.begin(), out.length, b.begin());
        out.source.can_id = f.id;
        return Status::ok;
    }
    std::size_t drain() noexcept override {
        const std::size_t n = bus_.queues[i_].size();
        bus_.queues[i_].clear();
        return n;
    }
    Counters counters() noexcept override { return {}; }
    std::size_t max_payload() const noexcept override { return max_; }
    Address local_address() const noexcept override { return {}; }
    int last_errno() const noexcept override { return 0; }

private:
    FrameBus& bus_;
    std::size_t i_, max_;
    std::size_t sent_ = 0;
};

// An A reply of module `address` (one package: 16 + payload + 4 bytes, several classic frames).
std::vector<std::uint8_t> a_reply(std::uint8_t address, double q, std::uint32_t cycle = 7) {
    std::vector<std::uint8_t> buf(256);
    vdc::CommA a;
    a.joint_position = q;
    const p::Encoded e = p::encode_a_reply(buf, p::ProtocolConfig{}, {cycle, 9, 0}, address, 0, a);
    EXPECT_TRUE(e.ok());
    buf.resize(e.length);
    return buf;
}

struct Pair {
    FrameBus bus{2};
    BusEnd* module_end;
    std::unique_ptr<CanMessageTransport> module, master;
    explicit Pair(p::CanMode mode) {
        const std::size_t frame = mode == p::CanMode::fd ? 64 : 8;
        auto m = std::make_unique<BusEnd>(bus, 0, frame);
        module_end = m.get();
        module = std::make_unique<CanMessageTransport>(std::move(m), mode, 3);
        master = std::make_unique<CanMessageTransport>(std::make_unique<BusEnd>(bus, 1, frame), mode);
    }
};

}  // namespace

// A message crosses intact and names its sender by the identifier's station (A_REPLY of node 3:
// node 3, to the master); on classic CAN it takes ceil(len / 7) frames.
TEST(CanMessageTransport, MessageCrossesSegmentedWithItsStationAsSource) {
    for (const p::CanMode mode : {p::CanMode::classic, p::CanMode::fd}) {
        Pair t(mode);
        const auto msg = a_reply(3, 0.25);
        ASSERT_EQ(t.module->send({}, msg), Status::ok);
        EXPECT_EQ(t.module->message_counters().segments_sent, p::can_segment_count(msg.size(), mode));
        EXPECT_EQ(t.bus.queues[1].size(), p::can_segment_count(msg.size(), mode));
        std::array<std::uint8_t, 1024> buf{};
        Received r;
        ASSERT_EQ(t.master->receive(buf, rt::now_ns(), r), Status::ok);
        EXPECT_EQ(r.source, (Address{{}, 3}));
        EXPECT_EQ(r.destination, (Address{{}, kCanMasterStation}));
        ASSERT_GE(r.length, msg.size());  // FD pads the last frame; the decoder ignores the tail
        EXPECT_TRUE(std::equal(msg.begin(), msg.end(), buf.begin()));
        const auto d = p::decode_a_reply(std::span(buf).first(r.length), p::ProtocolConfig{});
        ASSERT_TRUE(d.ok());
        EXPECT_EQ(d.value.address, 3);
        EXPECT_EQ(t.master->message_counters().messages_received, 1u);
        EXPECT_EQ(t.master->try_receive(buf, r), Status::timed_out);
    }
}

// The other direction: a B for module 3 comes from the master's station to node 3, whatever
// the function (a state command to node 3 names the same two stations).
TEST(CanMessageTransport, MastersMessagesComeFromTheMasterStationToTheNode) {
    Pair t(p::CanMode::fd);
    EXPECT_EQ(t.module->local_address(), (Address{{}, 3}));
    EXPECT_EQ(t.master->local_address(), (Address{{}, kCanMasterStation}));
    std::array<vdc::CommB, 1> one{};
    std::array<std::uint8_t, 256> b{};
    const p::Encoded e = p::encode_b(b, p::ProtocolConfig{}, {7, 9, 0}, 3, one);
    ASSERT_TRUE(e.ok());
    ASSERT_EQ(t.master->send({}, std::span(b).first(e.length)), Status::ok);
    EXPECT_EQ(t.bus.queues[0].front().id, p::can_id(p::CanFunction::b, 3));
    std::array<std::uint8_t, 1024> buf{};
    Received r;
    ASSERT_EQ(t.module->receive(buf, rt::now_ns(), r), Status::ok);
    EXPECT_EQ(r.source, (Address{{}, kCanMasterStation}));
    EXPECT_EQ(r.destination, (Address{{}, 3}));
    EXPECT_EQ(to_string(r.source), "CAN master");
    EXPECT_EQ(to_string(r.destination), "CAN node 3");
}

// A module that answers as another (its message says address 2, its frames go on node 3's
// identifier) is dropped: on CAN the identifier is the sender's identity.
TEST(CanMessageTransport, MessageOnAnotherModulesIdentifierIsDropped) {
    FrameBus bus(2);
    auto raw = std::make_unique<BusEnd>(bus, 0, 8);
    BusEnd& liar = *raw;
    CanMessageTransport master(std::make_unique<BusEnd>(bus, 1, 8), p::CanMode::classic);
    const auto msg = a_reply(2, 0.1);
    std::array<p::CanFrame, p::kMaxSegments> f{};
    const p::Encoded e = p::can_segment(msg, p::can_id(p::CanFunction::a_reply, 3), p::CanMode::classic, f);
    ASSERT_TRUE(e.ok());
    for (std::size_t i = 0; i < e.length; ++i) ASSERT_EQ(liar.send({{}, f[i].id}, {f[i].data.data(), f[i].len}), Status::ok);
    std::array<std::uint8_t, 1024> buf{};
    Received r;
    EXPECT_EQ(master.try_receive(buf, r), Status::timed_out);
    EXPECT_EQ(master.message_counters().identity_mismatch, 1u);
    EXPECT_EQ(master.message_counters().messages_received, 0u);
}

// A segment lost on the wire costs that message only: the next message on the identifier
// (its index 0) drops the partial one and arrives whole.
TEST(CanMessageTransport, LostSegmentCostsItsMessageOnly) {
    Pair t(p::CanMode::classic);
    const auto first = a_reply(4, 0.5, 10), second = a_reply(4, 0.75, 11);
    const std::size_t n = p::can_segment_count(first.size(), p::CanMode::classic);
    ASSERT_GE(n, 3u);
    t.module_end->drop_pattern.assign(n, false);
    t.module_end->drop_pattern[1] = true;  // the second segment of the first message
    ASSERT_EQ(t.module->send({}, first), Status::ok);
    ASSERT_EQ(t.module->send({}, second), Status::ok);
    std::array<std::uint8_t, 1024> buf{};
    Received r;
    ASSERT_EQ(t.master->try_receive(buf, r), Status::ok);
    const auto d = p::decode_a_reply(std::span(buf).first(r.length), p::ProtocolConfig{});
    ASSERT_TRUE(d.ok());
    EXPECT_EQ(d.value.header.cycle, 11u);
    EXPECT_EQ(t.master->try_receive(buf, r), Status::timed_out);
    EXPECT_EQ(t.master->message_counters().messages_received, 1u);
    EXPECT_GE(t.master->message_counters().segment_errors + t.master->message_counters().messages_lost, 1u);
}

// Two modules' segments interleave on the bus (different identifiers): both complete.
TEST(CanMessageTransport, InterleavedSendersBothComplete) {
    FrameBus bus(3);
    CanMessageTransport m1(std::make_unique<BusEnd>(bus, 0, 8), p::CanMode::classic);
    CanMessageTransport m2(std::make_unique<BusEnd>(bus, 1, 8), p::CanMode::classic);
    CanMessageTransport master(std::make_unique<BusEnd>(bus, 2, 8), p::CanMode::classic);
    ASSERT_EQ(m1.send({}, a_reply(1, 0.1)), Status::ok);
    ASSERT_EQ(m2.send({}, a_reply(2, 0.2)), Status::ok);
    // Interleave the master's queue: m1's and m2's frames alternately.
    auto& q = bus.queues[2];
    const std::size_t half = q.size() / 2;
    std::deque<Frame> mixed;
    for (std::size_t i = 0; i < half; ++i) {
        mixed.push_back(q[i]);
        mixed.push_back(q[half + i]);
    }
    q = mixed;
    std::array<std::uint8_t, 1024> buf{};
    Received r;
    std::vector<std::uint32_t> from;
    while (master.try_receive(buf, r) == Status::ok) from.push_back(r.source.can_id);
    ASSERT_EQ(from.size(), 2u);
    EXPECT_EQ(from[0], 1u);
    EXPECT_EQ(from[1], 2u);
}

// Every message up to max_payload() crosses CAN FD whole, however its last frame is padded:
// the reassembler keeps that padding (up to 15 bytes), so a 1024-byte slot takes at most 1009
// message bytes. Descriptor replies of 940..1009 bytes cover every last-frame length.
TEST(CanMessageTransport, EveryMessageUpToMaxPayloadCrossesCanFd) {
    Pair t(p::CanMode::fd);
    ASSERT_EQ(t.master->max_payload(), 1009u);
    const std::vector<std::uint8_t> text(1024, 'x');
    std::array<std::uint8_t, 2048> msg{};
    std::array<std::uint8_t, 1024> buf{};
    for (std::size_t m = t.master->max_payload() - 69; m <= t.master->max_payload(); ++m) {
        const std::size_t chunk = m - p::message_length(10);
        const p::Encoded e = p::encode_descriptor_read_reply(msg, {0, 0, 0}, p::Profile::compact16, 3,
                                                             {0, 1024, std::span(text).first(chunk)});
        ASSERT_TRUE(e.ok());
        ASSERT_EQ(e.length, m);
        ASSERT_EQ(t.module->send({}, std::span(msg).first(m)), Status::ok) << m;
        Received r;
        ASSERT_EQ(t.master->receive(buf, rt::now_ns(), r), Status::ok) << m << " bytes";
        EXPECT_TRUE(std::equal(msg.begin(), msg.begin() + static_cast<std::ptrdiff_t>(m), buf.begin())) << m;
    }
    EXPECT_EQ(t.master->message_counters().segment_errors, 0u);
    EXPECT_EQ(t.module->send({}, std::vector<std::uint8_t>(t.master->max_payload() + 1)), Status::too_large);
}

// What cannot go on one identifier is refused, not sent in part: a B for two modules, a
// message longer than 128 segments; a caller's short buffer gets the message truncated.
TEST(CanMessageTransport, RefusesWhatHasNoIdentifierAndTruncatesToTheBuffer) {
    Pair t(p::CanMode::classic);
    std::array<vdc::CommB, 2> two{};
    std::array<std::uint8_t, 256> b{};
    const p::Encoded e = p::encode_b(b, p::ProtocolConfig{}, {1, 9, 0}, 1, two);
    ASSERT_TRUE(e.ok());
    EXPECT_NE(t.master->send({}, std::span(b).first(e.length)), Status::ok);
    EXPECT_EQ(t.master->message_counters().unsendable, 1u);
    EXPECT_TRUE(t.bus.queues[0].empty());
    std::vector<std::uint8_t> huge(t.master->max_payload() + 1, 0);
    EXPECT_EQ(t.master->send({}, huge), Status::too_large);
    EXPECT_EQ(t.master->max_payload(), 896u);

    const auto msg = a_reply(5, 0.3);
    ASSERT_EQ(t.module->send({}, msg), Status::ok);
    std::array<std::uint8_t, 8> small{};
    Received r;
    EXPECT_EQ(t.master->try_receive(small, r), Status::truncated);
    EXPECT_EQ(r.length, small.size());
    EXPECT_EQ(r.wire_length, msg.size());
}
