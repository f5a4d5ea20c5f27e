// The bus edge of the operator tools: open `eth:IFACE` or `can:IFACE` as a station. On CAN
// the station is the master's (a CAN bus has one master station: a module answers
// management on the master's functions, docs/protocol.md §6.2), so a tool there shares it.
#pragma once
#include <memory>

#include "vdcbus/drivers/bus_spec.hpp"
#include "vdcbus/drivers/transport.hpp"
#include "vdcbus/protocol/config.hpp"

namespace vdc::station {

struct OpenedBus {
    std::unique_ptr<drv::Transport> transport;
    drv::Address all;  // every module: the group MAC, or CAN's "all" node
    bool can = false;
};
// Throws drv::TransportError naming the interface and what to do.
OpenedBus open_station(const drv::BusSpec& bus, const proto::ProtocolConfig& protocol = {});

// The largest descriptor chunk one reply can carry on `transport`.
std::uint16_t descriptor_chunk_for(const drv::Transport& transport);

}  // namespace vdc::station
