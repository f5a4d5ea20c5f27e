// The bit rates the kernel has set on a SocketCAN interface (`ip link set can0 type can
// bitrate 1000000 dbitrate 5000000 fd on`), read over rtnetlink (IFLA_CAN_BITTIMING and
// IFLA_CAN_DATA_BITTIMING). A virtual interface (vcan) has none: then nullopt, and the caller
// asks the operator for them.
#pragma once
#include <cstdint>
#include <optional>
#include <string>

namespace vdc::drv {

struct CanBitrates {
    std::uint32_t arbitration = 0;  // bit/s, nominal
    std::uint32_t data = 0;         // bit/s, CAN FD data phase (0: none set)
};

// nullopt when the interface does not exist, is not a CAN controller, or reports no bit timing.
std::optional<CanBitrates> read_can_bitrates(const std::string& interface);

}  // namespace vdc::drv
