// vdc-replay's pure parts: when each frame is due (fast, timed with a speed factor, a fixed
// rate), which frames are sent (the master's by default; --type and --source), and where a
// frame for one recorded module goes (learned by serial, recorded, fixed).
#include <gtest/gtest.h>

#include <stdexcept>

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
