// CAN identifiers, filters, segmentation and reassembly with interleaving and loss.
#include <gtest/gtest.h>

#include <array>
#include <vector>

#include "vdcbus/protocol/can.hpp"
#include "vdcbus/protocol/cyclic.hpp"

using namespace vdc;
using namespace vdc::proto;

namespace {

std::vector<std::uint8_t> b_for(std::uint8_t k, double vx) {
    std::array<CommB, 1> v{};
    v[0].velocity[0] = vx;
    std::vector<std::uint8_t> buf(200);
    const Encoded e = encode_b(buf, ProtocolConfig{}, {11, 3, 2}, k, v);
    EXPECT_TRUE(e.ok());
    buf.resize(e.length);
    return buf;
}

std::vector<CanFrame> segment(const std::vector<std::uint8_t>& m, CanMode mode) {
    const auto id = can_id_for_message(m);
    EXPECT_TRUE(id.ok());
    std::vector<CanFrame> f(kMaxSegments);
    const Encoded e = can_segment(m, id.value, mode, f);
    EXPECT_TRUE(e.ok());
    f.resize(e.length);
    return f;
}

}  // namespace

TEST(CanId, SchemeAndPriority) {
    EXPECT_EQ(can_id(CanFunction::b, 3), 0x183u);
    EXPECT_EQ(can_id_function(0x183), 3);
    EXPECT_EQ(can_id_node(0x183), 3);
    // Lower id wins arbitration: broadcast stop < fault report < D < B < A request < replies.
    EXPECT_LT(can_id(CanFunction::state_command, kCanNodeAll), can_id(CanFunction::status_report, 1));
    EXPECT_LT(can_id(CanFunction::d, 126), can_id(CanFunction::b, 1));
    EXPECT_LT(can_id(CanFunction::b, 126), can_id(CanFunction::a_request, kCanNodeAll));
    EXPECT_EQ(can_id_for_message(b_for(5, 0)).value, can_id(CanFunction::b, 5));
    EXPECT_EQ(can_node(kBroadcast).value, kCanNodeAll);
    EXPECT_EQ(can_node(200).error, Error::bad_address);
    // A B message for two modules cannot go on one identifier.
    std::array<CommB, 2> two{};
    std::array<std::uint8_t, 200> buf{};
    const Encoded e = encode_b(buf, ProtocolConfig{}, {}, 1, two);
    EXPECT_EQ(can_id_for_message(std::span(buf).first(e.length)).error, Error::bad_module_count);
}

TEST(CanFilters, ModuleAcceptsOnlyItsTraffic) {
    const auto f = can_filters_for_module(4);
    auto accepts = [&](std::uint32_t id) {
        for (const auto& x : f) if (can_filter_match(x, id)) return true;
        return false;
    };
    EXPECT_TRUE(accepts(can_id(CanFunction::b, 4)));
    EXPECT_TRUE(accepts(can_id(CanFunction::d, 4)));
    EXPECT_TRUE(accepts(can_id(CanFunction::a_request, kCanNodeAll)));
    EXPECT_TRUE(accepts(can_id(CanFunction::state_command, kCanNodeAll)));
    EXPECT_TRUE(accepts(can_id(CanFunction::mgmt_request, 4)));
    EXPECT_FALSE(accepts(can_id(CanFunction::b, 5)));
    EXPECT_FALSE(accepts(can_id(CanFunction::a_reply, 4)));    // other modules' replies
    EXPECT_FALSE(accepts(can_id(CanFunction::c_reply, 4)));
    const auto m = can_filters_for_master();
    auto master = [&](std::uint32_t id) {
        for (const auto& x : m) if (can_filter_match(x, id)) return true;
        return false;
    };
    for (std::uint8_t k = 1; k <= kCanMaxNode; ++k) {
        EXPECT_TRUE(master(can_id(CanFunction::a_reply, k)));
        EXPECT_TRUE(master(can_id(CanFunction::c_reply, k)));
        EXPECT_TRUE(master(can_id(CanFunction::status_report, k)));
        EXPECT_FALSE(master(can_id(CanFunction::b, k)));  // its own transmissions
    }
}

TEST(CanSegment, FdCompactPackageIsOneFrame) {
    const auto m = b_for(1, 0.5);
    ASSERT_EQ(m.size(), 56u);  // 16 + 2 + 34 + 4
    const auto f = segment(m, CanMode::fd);
    ASSERT_EQ(f.size(), 1u);
    EXPECT_EQ(f[0].len, 64);  // 57 bytes rounded to the next CAN FD length
    EXPECT_EQ(f[0].data[0], kSegLast);
    EXPECT_EQ(f[0].flags, kCanFlagFd | kCanFlagBrs);
    CanReassembler r;
    const auto res = r.push(f[0]);
    ASSERT_EQ(res.status, CanReassembler::Status::complete);
    const auto d = decode_b_for(res.message, ProtocolConfig{}, 1);  // padding after the CRC is ignored
    ASSERT_TRUE(d.ok()) << to_string(d.error);
    EXPECT_NEAR(d.value.value.velocity[0], 0.5, 4.0 / 32767 / 2);
}

TEST(CanSegment, ClassicInterleavedModulesReassemble) {
    // Three modules' B messages, 8 classic frames each, sent round robin.
    std::vector<std::vector<CanFrame>> per;
    for (std::uint8_t k = 1; k <= 3; ++k) per.push_back(segment(b_for(k, 0.1 * k), CanMode::classic));
    ASSERT_EQ(per[0].size(), 8u);  // ceil(56 / 7)
    EXPECT_EQ(per[0][7].len, 8);   // 56 = 7·8: the last segment carries 7 bytes too
    CanReassembler r;
    int done = 0;
    for (std::size_t i = 0; i < 8; ++i)
        for (int k = 2; k >= 0; --k) {
            const auto res = r.push(per[k][i]);
            ASSERT_NE(res.status, CanReassembler::Status::error) << to_string(res.error);
            if (res.status == CanReassembler::Status::complete) {
                const std::uint8_t addr = can_id_node(res.id);
                const auto d = decode_b_for(res.message, ProtocolConfig{}, addr);
                ASSERT_TRUE(d.ok()) << to_string(d.error);
                EXPECT_NEAR(d.value.value.velocity[0], 0.1 * addr, 4.0 / 32767 / 2);
                ++done;
            }
        }
    EXPECT_EQ(done, 3);
    EXPECT_EQ(r.messages_completed(), 3u);
    EXPECT_EQ(r.messages_lost(), 0u);
}

TEST(CanSegment, LossAndReorderDetected) {
    const auto f = segment(b_for(2, 0.2), CanMode::classic);
    {
        CanReassembler r;  // a middle segment lost
        r.push(f[0]);
        r.push(f[1]);
        const auto res = r.push(f[3]);
        EXPECT_EQ(res.status, CanReassembler::Status::error);
        EXPECT_EQ(res.error, Error::segment_out_of_order);
        EXPECT_EQ(r.messages_lost(), 1u);
        // The rest of that message has no start any more.
        EXPECT_EQ(r.push(f[4]).error, Error::segment_without_start);
    }
    {
        CanReassembler r;  // last segment lost: found by the next message's start
        for (std::size_t i = 0; i + 1 < f.size(); ++i) r.push(f[i]);
        for (std::size_t i = 0; i < f.size(); ++i) {
            const auto res = r.push(f[i]);
            if (i + 1 == f.size()) { EXPECT_EQ(res.status, CanReassembler::Status::complete); }
        }
        EXPECT_EQ(r.messages_lost(), 1u);
        EXPECT_EQ(r.messages_completed(), 1u);
    }
    {
        CanReassembler r;  // duplicate segment
        r.push(f[0]);
        r.push(f[1]);
        EXPECT_EQ(r.push(f[1]).error, Error::segment_out_of_order);
    }
    {
        CanReassembler r;  // watchdog
        r.push(f[0]);
        r.abandon_all();
        EXPECT_EQ(r.messages_lost(), 1u);
    }
    {
        CanReassembler r;  // corruption that CAN's CRC missed is still caught end to end
        auto g = f;
        g[3].data[2] ^= 0x04;
        CanReassembler::Result res;
        for (const auto& x : g) res = r.push(x);
        ASSERT_EQ(res.status, CanReassembler::Status::complete);
        EXPECT_EQ(decode_b_for(res.message, ProtocolConfig{}, 2).error, Error::bad_crc);
    }
}

TEST(CanSegment, SlotsAndLimits) {
    CanReassembler r;
    CanFrame f;
    f.len = 8;
    f.data[0] = 0;  // first segment, not last
    for (std::uint32_t id = 0; id < CanReassembler::kSlots; ++id) {
        f.id = id;
        EXPECT_EQ(r.push(f).status, CanReassembler::Status::incomplete);
    }
    f.id = 0x500;
    EXPECT_EQ(r.push(f).error, Error::no_slot);
    CanFrame empty;
    empty.len = 0;
    EXPECT_EQ(r.push(empty).error, Error::bad_length);
    std::vector<std::uint8_t> huge(kMaxSegments * 7 + 1);
    std::vector<CanFrame> out(kMaxSegments + 1);
    EXPECT_EQ(can_segment(huge, 1, CanMode::classic, out).error, Error::too_long);
    EXPECT_EQ(canfd_round_length(9), 12);
    EXPECT_EQ(canfd_round_length(33), 48);
    EXPECT_EQ(canfd_round_length(8), 8);
}
