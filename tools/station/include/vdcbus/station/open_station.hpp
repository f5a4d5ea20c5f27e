// The bus edge of the operator tools: open `eth:IFACE` or `can:IFACE` as a station. On CAN
// the station is the master's (a CAN bus has one master station: a module answers
// management on the master's functions, docs/protocol.md §6.2), so a tool there shares it.
#pragma once
#include <memory>
#include <stdexcept>
#include <string>

#include "vdcbus/drivers/bus_spec.hpp"
#include "vdcbus/drivers/transport.hpp"
#include "vdcbus/protocol/config.hpp"
#include "vdcbus/station/station.hpp"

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

// What the operator tools' --bus, --auth-key and --timeout make: the bus opened as a station and
// the station's options for it (identity, key, timeout, descriptor chunk).
struct ToolBus {
    drv::BusSpec spec;
    OpenedBus bus;
    StationOptions options;
};
class ToolBusError : public std::runtime_error {
public:
    ToolBusError(const std::string& what, int exit_code) : std::runtime_error(what), exit_code_(exit_code) {}
    int exit_code() const noexcept { return exit_code_; }  // 2: a bad --bus or key file; 1: the bus failed

private:
    int exit_code_;
};
ToolBus open_tool_bus(const std::string& bus_text, const std::string& auth_key_file, double timeout_ms);

}  // namespace vdc::station
