// The one-word bus of vdc-master and vdc-moduled (--bus eth:IFACE | can:IFACE), and how a
// station is named in their messages.
#include <gtest/gtest.h>

#include "vdcbus/drivers/bus_spec.hpp"
#include "vdcbus/drivers/transport.hpp"

using namespace vdc::drv;

TEST(BusSpec, ParsesBothKindsAndSpellsThemBack) {
    std::string why;
    const auto e = parse_bus_spec("eth:vdcbus0", why);
    ASSERT_TRUE(e);
    EXPECT_EQ(e->kind, BusKind::eth);
    EXPECT_EQ(e->interface, "vdcbus0");
    EXPECT_EQ(to_string(*e), "eth:vdcbus0");
    const auto c = parse_bus_spec("can:vcan0", why);
    ASSERT_TRUE(c);
    EXPECT_EQ(c->kind, BusKind::can);
    EXPECT_EQ(to_string(*c), "can:vcan0");
}

TEST(BusSpec, RefusesWhatIsNotABusSayingWhatIsAllowed) {
    for (const char* bad : {"vdcbus0", "eth:", "usb:ttyACM0", "can:a/b", "eth:abcdefghijklmnop", "can:two words", ""}) {
        std::string why;
        EXPECT_FALSE(parse_bus_spec(bad, why)) << bad;
        EXPECT_NE(why.find(std::string("'") + bad + "'"), std::string::npos) << why;
    }
    std::string why;
    EXPECT_FALSE(parse_bus_spec("usb:x", why));
    EXPECT_NE(why.find("eth:IFACE"), std::string::npos) << why;
    EXPECT_NE(why.find("can:IFACE"), std::string::npos) << why;
}

TEST(BusSpec, StationsAreNamedByTheirBus) {
    EXPECT_EQ(to_string(Address{{0x02, 0x76, 0x64, 0x63, 0x00, 0x02}, 0}), "02:76:64:63:00:02");
    EXPECT_EQ(to_string(Address{{}, 3}), "CAN node 3");
    EXPECT_EQ(to_string(Address{{}, kCanMasterStation}), "CAN master");
    EXPECT_EQ(to_string(Address{{}, 0x7F}), "CAN all nodes");
}
