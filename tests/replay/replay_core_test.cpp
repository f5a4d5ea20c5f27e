// vdc-replay's pure parts: when each frame is due (fast, timed with a speed factor, a fixed
// rate), which frames are sent (the master's by default; --type and --source; on CAN per
// reassembled message), and where a frame for one recorded module goes (learned by serial,
// recorded, fixed).
#include <gtest/gtest.h>

#include <stdexcept>

#include "vdcbus/protocol/cyclic.hpp"
#include "vdcbus/protocol/management.hpp"

#include "can_selection.hpp"
#include "pacing.hpp"
#include "selection.hpp"
#include "type_names.hpp"
#include "unicast_map.hpp"

using namespace vdc;
using replay::Pacing;
using replay::Verdict;

TEST(ReplayPacing, FastIsAlwaysDueTimedKeepsTheGapsRateSpacesEvenly) {
    const Pacing fast{};
    EXPECT_EQ(replay::due_ns(fast, 1000, 5'000'000, 9'000'000, 7), 1000);
    const Pacing timed{Pacing::Mode::timed, 1.0, 0.0};
    EXPECT_EQ(replay::due_ns(timed, 1000, 5'000'000, 5'000'000, 0), 1000);
    EXPECT_EQ(replay::due_ns(timed, 1000, 5'000'000, 5'250'000, 1), 251'000);
    const Pacing twice{Pacing::Mode::timed, 2.0, 0.0};
    EXPECT_EQ(replay::due_ns(twice, 1000, 5'000'000, 5'250'000, 1), 126'000);
    // A stamp before the first (capture out of order) is due at once, not in the past.
    EXPECT_EQ(replay::due_ns(timed, 1000, 5'000'000, 4'000'000, 2), 1000);
    const Pacing rate{Pacing::Mode::rate, 1.0, 1000.0};
    EXPECT_EQ(replay::due_ns(rate, 1000, 0, 123, 0), 1000);
    EXPECT_EQ(replay::due_ns(rate, 1000, 0, 123, 3), 3'001'000);
}

TEST(ReplayTypes, ListsByNameAnyCaseAndTheGroups) {
    using proto::MsgType;
    EXPECT_EQ(dump::parse_type_list("d, A_Reply"), (std::set<MsgType>{MsgType::d, MsgType::a_reply}));
    const auto master = dump::parse_type_list("master");
    EXPECT_EQ(master, (std::set<MsgType>{MsgType::a_request, MsgType::b, MsgType::d, MsgType::discovery_request,
                                         MsgType::descriptor_read_request, MsgType::configure, MsgType::state_command,
                                         MsgType::diagnostics_request}));
    const auto module = dump::parse_type_list("module");
    EXPECT_EQ(module.count(MsgType::a_reply) + module.count(MsgType::c_reply) + module.count(MsgType::status_report) +
                  module.count(MsgType::discovery_reply) + module.count(MsgType::descriptor_read_reply) +
                  module.count(MsgType::diagnostics_reply),
              6u);
    EXPECT_EQ(module.count(MsgType::d), 0u);
    try {
        dump::parse_type_list("d,e");
        FAIL() << "'e' accepted";
    } catch (const std::invalid_argument& e) {
        EXPECT_NE(std::string(e.what()).find("'e' is not a message type"), std::string::npos) << e.what();
        EXPECT_NE(std::string(e.what()).find("a_request, a_reply, b"), std::string::npos) << e.what();
    }
    EXPECT_THROW(dump::parse_type_list(""), std::invalid_argument);
}

namespace {
dump::DecodedFrame frame(proto::MsgType t, proto::MacAddress src) {
    dump::DecodedFrame f;
    f.ethernet_ok = f.is_vdc = f.header_read = f.type_known = f.crc_checked = f.crc_ok = true;
    f.captured = f.wire_length = 60;
    f.header.type = t;
    f.eth.src = src;
    return f;
}
}  // namespace

TEST(ReplaySelection, MasterFramesByDefaultAndWhatIsNeverSent) {
    const proto::MacAddress m{2, 0, 0, 0, 0, 1}, other{2, 0, 0, 0, 0, 2};
    const replay::Selection s = replay::master_frames();
    EXPECT_EQ(s.judge(frame(proto::MsgType::d, m)), Verdict::send);
    EXPECT_EQ(s.judge(frame(proto::MsgType::configure, m)), Verdict::send);
    EXPECT_EQ(s.judge(frame(proto::MsgType::a_reply, m)), Verdict::type);
    EXPECT_EQ(s.judge(frame(proto::MsgType::status_report, m)), Verdict::type);
    auto bad = frame(proto::MsgType::d, m);
    bad.crc_ok = false;
    EXPECT_EQ(s.judge(bad), Verdict::corrupt);
    auto cut = frame(proto::MsgType::d, m);
    cut.captured = 40;
    EXPECT_EQ(s.judge(cut), Verdict::cut);
    auto ip = frame(proto::MsgType::d, m);
    ip.is_vdc = false;
    EXPECT_EQ(s.judge(ip), Verdict::not_vdc);
    replay::Selection by_source = s;
    by_source.sources = {m};
    EXPECT_EQ(by_source.judge(frame(proto::MsgType::d, m)), Verdict::send);
    EXPECT_EQ(by_source.judge(frame(proto::MsgType::d, other)), Verdict::source);
}

TEST(ReplayMac, ParsesAndPrints) {
    EXPECT_EQ(replay::parse_mac("02:0A:0b:00:00:ff"), (proto::MacAddress{2, 10, 11, 0, 0, 255}));
    EXPECT_EQ(replay::parse_mac("02-00-00-00-00-01"), (proto::MacAddress{2, 0, 0, 0, 0, 1}));
    EXPECT_EQ(replay::mac_text({2, 10, 11, 0, 0, 255}), "02:0a:0b:00:00:ff");
    EXPECT_THROW(replay::parse_mac("02:00:00:00:00"), std::invalid_argument);
    EXPECT_THROW(replay::parse_mac("02:00:00:00:00:0g"), std::invalid_argument);
}

TEST(ReplayUnicast, LearnsTheLiveModuleBySerialAndKeepsGroups) {
    const proto::MacAddress rec1{2, 0, 0, 0, 0, 1}, rec2{2, 0, 0, 0, 0, 2}, live1{2, 0, 0, 0, 1, 1},
        group{0x01, 0x80, 0xc2, 0, 0, 0x42};
    replay::UnicastMap map;
    EXPECT_EQ(map.destination(group), group);
    EXPECT_EQ(map.destination(rec1), std::nullopt);  // nothing known yet
    map.recorded_reply(rec1, "m1");
    map.recorded_reply(rec2, "m2");
    EXPECT_EQ(map.recorded_serial(rec1), "m1");
    EXPECT_EQ(map.destination(rec1), std::nullopt);  // no live module with serial m1 yet
    map.live_reply(live1, "m1");
    EXPECT_EQ(map.destination(rec1), live1);
    EXPECT_EQ(map.destination(rec2), std::nullopt);
    EXPECT_EQ(map.learned().size(), 1u);
    EXPECT_EQ(map.learned().at(rec1), live1);

    const replay::UnicastMap recorded(replay::UnicastMap::Mode::recorded);
    EXPECT_EQ(recorded.destination(rec2), rec2);
    const replay::UnicastMap fixed(replay::UnicastMap::Mode::fixed, live1);
    EXPECT_EQ(fixed.destination(rec2), live1);
    EXPECT_EQ(fixed.destination(group), group);
}

namespace {

// `msg` cut into frames on its protocol identifier (classic CAN or FD with BRS), as records.
std::vector<dump::CanRecord> can_frames(std::span<const std::uint8_t> msg, proto::CanMode mode, std::int64_t ts) {
    const auto id = proto::can_id_for_message(msg);
    EXPECT_TRUE(id.ok());
    std::vector<proto::CanFrame> seg(proto::kMaxSegments);
    const proto::Encoded e = proto::can_segment(msg, id.value, mode, seg);
    EXPECT_TRUE(e.ok());
    std::vector<dump::CanRecord> out;
    for (std::size_t i = 0; i < e.length; ++i) {
        dump::CanRecord r;
        r.timestamp_ns = ts + static_cast<std::int64_t>(i);
        r.can_id = seg[i].id;
        r.fd = mode == proto::CanMode::fd;
        r.fd_flags = r.fd ? dump::kCanFdBrs : 0;
        r.len = seg[i].len;
        std::copy_n(seg[i].data.begin(), seg[i].len, r.data.begin());
        out.push_back(r);
    }
    return out;
}

std::vector<Verdict> verdicts(const std::vector<dump::CanRecord>& log, const std::set<proto::MsgType>& types) {
    std::vector<Verdict> v;
    for (const auto& c : replay::choose_can_frames(log, types)) v.push_back(c.verdict);
    return v;
}

}  // namespace

// Per message on CAN: a CONFIGURE in several classic segments, interleaved with an A_REQUEST's
// and the module's A_REPLY's segments, is sent whole (each of its segments, typed CONFIGURE); the
// module's reply and an extended-identifier frame are not; with --type module only the reply is.
TEST(ReplayCanSelection, SegmentsOfAMessageAreChosenTogetherByItsType) {
    const proto::ProtocolConfig pc;
    std::array<std::uint8_t, 256> b1{}, b2{}, b3{};
    proto::Configure c;
    c.address = 2;
    const auto conf = proto::encode_configure(b1, {0, 0, 1, {}}, proto::Profile::compact16, 2, c);
    const auto areq = proto::encode_a_request(b2, pc, {7, 1, 2, {}}, 2, 1);
    const auto arep = proto::encode_a_reply(b3, pc, {7, 1, 0}, 2, 0, CommA{});
    ASSERT_TRUE(conf.ok() && areq.ok() && arep.ok());
    const auto seg = can_frames(std::span(b1).first(conf.length), proto::CanMode::classic, 100);
    const auto req = can_frames(std::span(b2).first(areq.length), proto::CanMode::classic, 200);
    const auto rep = can_frames(std::span(b3).first(arep.length), proto::CanMode::classic, 300);
    ASSERT_GE(seg.size(), 3u);
    ASSERT_GE(req.size(), 2u);
    ASSERT_GE(rep.size(), 2u);
    // Round robin over the three messages, as their senders' frames interleave on a bus.
    std::vector<dump::CanRecord> log;
    std::vector<proto::MsgType> type_of;
    for (std::size_t i = 0; i < std::max({seg.size(), req.size(), rep.size()}); ++i) {
        if (i < seg.size()) log.push_back(seg[i]), type_of.push_back(proto::MsgType::configure);
        if (i < req.size()) log.push_back(req[i]), type_of.push_back(proto::MsgType::a_request);
        if (i < rep.size()) log.push_back(rep[i]), type_of.push_back(proto::MsgType::a_reply);
    }
    dump::CanRecord ext;
    ext.can_id = 0x12345 | dump::kCanEffFlag;
    ext.len = 1;
    log.push_back(ext);

    const auto master = replay::choose_can_frames(log, dump::parse_type_list("master"));
    const auto module = verdicts(log, dump::parse_type_list("module"));
    ASSERT_EQ(master.size(), log.size());
    for (std::size_t i = 0; i + 1 < log.size(); ++i) {
        const bool from_master = type_of[i] != proto::MsgType::a_reply;
        EXPECT_EQ(master[i].verdict, from_master ? Verdict::send : Verdict::type) << i;
        EXPECT_EQ(master[i].type, type_of[i]) << i;
        EXPECT_EQ(module[i], from_master ? Verdict::type : Verdict::send) << i;
    }
    EXPECT_EQ(master.back().verdict, Verdict::not_vdc);
    EXPECT_EQ(module.back(), Verdict::not_vdc);
}

// A message whose last segment never came (a new index 0 on its identifier, or the log's end) is
// not sent, nor one whose reassembled bytes fail the CRC; the complete one between them is.
TEST(ReplayCanSelection, IncompleteAndCorruptMessagesAreNotSent) {
    const proto::ProtocolConfig pc;
    std::array<std::uint8_t, 256> b{};
    const auto areq = proto::encode_a_request(b, pc, {7, 1, 2, {}}, 2, 1);
    ASSERT_TRUE(areq.ok());
    const auto req = can_frames(std::span(b).first(areq.length), proto::CanMode::classic, 0);
    ASSERT_GE(req.size(), 2u);
    auto bad = req;
    bad.back().data[1] ^= 0xFF;  // inside the message: the CRC fails
    std::vector<dump::CanRecord> log{req[0]};
    std::vector<Verdict> want{Verdict::incomplete};
    log.insert(log.end(), req.begin(), req.end());
    want.insert(want.end(), req.size(), Verdict::send);
    log.insert(log.end(), bad.begin(), bad.end());
    want.insert(want.end(), bad.size(), Verdict::corrupt);
    log.push_back(req[0]);
    want.push_back(Verdict::incomplete);
    EXPECT_EQ(verdicts(log, {}), want);
    EXPECT_STREQ(replay::verdict_name(Verdict::incomplete), "incomplete");
    // On CAN FD the same A_REQUEST is one frame.
    const auto fd = can_frames(std::span(b).first(areq.length), proto::CanMode::fd, 0);
    ASSERT_EQ(fd.size(), 1u);
    EXPECT_EQ(verdicts(fd, dump::parse_type_list("master")), std::vector<Verdict>{Verdict::send});
}
