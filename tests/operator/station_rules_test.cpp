// Whether a station may command a module, from the module's DIAGNOSTICS_REPLY alone
// (station::command_refusal): the rules of docs/protocol.md §5.4 as the tools apply them
// before they send anything.
#include <gtest/gtest.h>

#include "vdcbus/station/station.hpp"

using namespace vdc;
namespace p = vdc::proto;

namespace {
drv::StationBytes mac(std::uint8_t last) { return {{2, 0, 0, 0, 0, last}, 6}; }
}  // namespace

TEST(StationRules, OnlyTheConfiguringStationMayCommand) {
    p::DiagnosticsReply d;
    d.state = p::ModuleState::fault;
    d.session = 0x4747;
    d.owner = mac(1).bytes;
    // Its session has ended (watchdog): still only its station, every command.
    for (auto c : {p::StateCommandCode::enable, p::StateCommandCode::disable, p::StateCommandCode::stop,
                   p::StateCommandCode::reset}) {
        EXPECT_FALSE(station::command_refusal(d, mac(1), c, false)) << static_cast<int>(c);
        const auto no = station::command_refusal(d, mac(9), c, false);
        ASSERT_TRUE(no) << static_cast<int>(c);
        EXPECT_NE(no->find("only from the station that configured it"), std::string::npos) << *no;
    }
}

TEST(StationRules, ANeverConfiguredModuleTakesOnlyStopAndReset) {
    p::DiagnosticsReply d;  // session 0, no owner
    EXPECT_TRUE(station::command_refusal(d, mac(9), p::StateCommandCode::enable, false));
    EXPECT_TRUE(station::command_refusal(d, mac(9), p::StateCommandCode::disable, false));
    EXPECT_FALSE(station::command_refusal(d, mac(9), p::StateCommandCode::stop, false));
    EXPECT_FALSE(station::command_refusal(d, mac(9), p::StateCommandCode::reset, false));
}

TEST(StationRules, WithAKeyOnlyTheTakeoverResetCanBeSent) {
    p::DiagnosticsReply d;
    d.state = p::ModuleState::fault;
    d.session = 3;
    d.owner = mac(1).bytes;
    EXPECT_FALSE(station::command_refusal(d, mac(1), p::StateCommandCode::reset, true));
    for (auto c : {p::StateCommandCode::enable, p::StateCommandCode::disable, p::StateCommandCode::stop}) {
        const auto no = station::command_refusal(d, mac(1), c, true);
        ASSERT_TRUE(no);
        EXPECT_NE(no->find("module key"), std::string::npos) << *no;
    }
}
