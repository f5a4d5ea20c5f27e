#include "vdcbus/station/open_station.hpp"

#include <algorithm>

#include "vdcbus/drivers/can_message_transport.hpp"
#include "vdcbus/drivers/eth_transport.hpp"
#include "vdcbus/protocol/auth.hpp"
#include "vdcbus/protocol/can.hpp"
#include "vdcbus/protocol/management.hpp"
#include "vdcbus/robot/key_file.hpp"

namespace vdc::station {

OpenedBus open_station(const drv::BusSpec& bus, const proto::ProtocolConfig& protocol) {
    OpenedBus b;
    if (bus.kind == drv::BusKind::can) {
        b.transport = drv::open_can_station(bus.interface, drv::kCanMasterStation);
        b.all = drv::Address{{}, proto::kCanNodeAll};
        b.can = true;
        return b;
    }
    drv::EthConfig ec;
    ec.interface = bus.interface;
    ec.ethertype = protocol.ethertype;
    ec.group = protocol.group_mac;  // a master's group frames reach us: is one cycling?
    b.transport = std::make_unique<drv::EthTransport>(ec);
    b.all = drv::Address{protocol.group_mac, 0};
    return b;
}

std::uint16_t descriptor_chunk_for(const drv::Transport& transport) {
    // One reply: 10 bytes of offset, total and length before the chunk, and room for a tag.
    const std::size_t frame = transport.max_payload();
    const std::size_t overhead = proto::message_length(10, proto::kNonceBytes + proto::kAuthTagBytes);
    const std::size_t room = frame > overhead ? frame - overhead : 0;
    return static_cast<std::uint16_t>(std::min<std::size_t>(room, proto::kMaxDescriptorChunk));
}

ToolBus open_tool_bus(const std::string& bus_text, const std::string& auth_key_file, double timeout_ms) {
    ToolBus t;
    std::string why;
    const auto spec = drv::parse_bus_spec(bus_text, why);
    if (!spec) throw ToolBusError("--bus '" + bus_text + "': " + why, 2);
    t.spec = *spec;
    try {
        if (!auth_key_file.empty()) t.options.key = load_bus_key(auth_key_file);
    } catch (const std::exception& e) {
        throw ToolBusError(std::string("--auth-key: ") + e.what(), 2);
    }
    try {
        t.bus = open_station(t.spec);
    } catch (const std::exception& e) {
        throw ToolBusError(e.what(), 1);
    }
    t.options.identity = drv::station_bytes(t.bus.transport->local_address());
    t.options.all = t.bus.all;
    t.options.reply_timeout_ns = static_cast<std::int64_t>(timeout_ms * 1e6);
    t.options.descriptor_chunk = descriptor_chunk_for(*t.bus.transport);
    return t;
}

}  // namespace vdc::station
