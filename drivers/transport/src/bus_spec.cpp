#include "vdcbus/drivers/bus_spec.hpp"

#include <net/if.h>

namespace vdc::drv {

std::optional<BusSpec> parse_bus_spec(const std::string& text, std::string& error) {
    const auto colon = text.find(':');
    const std::string kind = colon == std::string::npos ? std::string() : text.substr(0, colon);
    const std::string iface = colon == std::string::npos ? std::string() : text.substr(colon + 1);
    if (kind != "eth" && kind != "can") {
        error = "'" + text + "': allowed eth:IFACE (raw Ethernet) or can:IFACE (SocketCAN, FD or classic)";
        return std::nullopt;
    }
    if (iface.empty() || iface.size() >= IFNAMSIZ || iface.find_first_of("/: \t") != std::string::npos) {
        error = "'" + text + "': the interface name must be 1-" + std::to_string(IFNAMSIZ - 1) +
                " characters without '/', ':' or blanks";
        return std::nullopt;
    }
    return BusSpec{kind == "eth" ? BusKind::eth : BusKind::can, iface};
}

std::string to_string(const BusSpec& b) { return (b.kind == BusKind::eth ? "eth:" : "can:") + b.interface; }

}  // namespace vdc::drv
