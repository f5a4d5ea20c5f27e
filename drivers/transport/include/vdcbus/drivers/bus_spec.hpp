// Which bus a program talks on, as one command-line word: `eth:IFACE` (raw Ethernet) or
// `can:IFACE` (SocketCAN; CAN FD when the interface's MTU is 72, classic CAN when it is 16).
// vdc-master and vdc-moduled take it as --bus; their --interface IFACE means eth:IFACE.
#pragma once
#include <optional>
#include <string>

namespace vdc::drv {

enum class BusKind : unsigned char { eth, can };

struct BusSpec {
    BusKind kind = BusKind::eth;
    std::string interface;
};

// nullopt, with `error` saying what is allowed, for anything else (an empty interface, a
// name longer than IFNAMSIZ - 1, an unknown kind).
std::optional<BusSpec> parse_bus_spec(const std::string& text, std::string& error);
// "eth:vdcbus0", "can:vcan0": the inverse of parse_bus_spec.
std::string to_string(const BusSpec& b);

}  // namespace vdc::drv
