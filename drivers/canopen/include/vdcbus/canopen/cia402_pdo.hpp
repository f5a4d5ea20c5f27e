// The PDOs of this project's cyclic synchronous torque link:
//   RPDO1 (0x200 + node): controlword 0x6040 (16) + target torque 0x6071 (16)       4 bytes
//   TPDO1 (0x180 + node): statusword 0x6041 (16) + position actual 0x6064 (32)      6 bytes
//   TPDO2 (0x280 + node): velocity actual 0x606C (32) + torque actual 0x6077 (16)   6 bytes
// The TPDOs are synchronous (transmission type 1: sampled at every SYNC); RPDO1 is event-
// driven (255: it acts when it arrives), so a torque computed at D acts at once while the
// SYNC that samples the joint can go shortly before the next A (docs/canopen.md, "Timing").
// The host configures them with pdo_config_writes(); the device packs them from its mapping;
// these structs read and write the frames on the host's side.
#pragma once
#include <cstdint>
#include <optional>

#include "vdcbus/canopen/frame.hpp"
#include "vdcbus/canopen/pdo_mapping.hpp"

namespace vdc::canopen::cia402 {

PdoConfig rpdo1_config(std::uint8_t node);
PdoConfig tpdo1_config(std::uint8_t node);
PdoConfig tpdo2_config(std::uint8_t node);

struct Rpdo1 {
    std::uint16_t controlword = 0;
    std::int16_t target_torque = 0;  // per mille of rated torque
};
struct Tpdo1 {
    std::uint16_t statusword = 0;
    std::int32_t position = 0;  // increments
};
struct Tpdo2 {
    std::int32_t velocity = 0;  // increments/s
    std::int16_t torque = 0;    // per mille of rated torque
};

Frame encode(std::uint8_t node, const Rpdo1& p) noexcept;
std::optional<Rpdo1> decode_rpdo1(const Frame& f) noexcept;  // 4 bytes at least
Frame encode(std::uint8_t node, const Tpdo1& p) noexcept;
std::optional<Tpdo1> decode_tpdo1(const Frame& f) noexcept;  // 6 bytes at least
Frame encode(std::uint8_t node, const Tpdo2& p) noexcept;
std::optional<Tpdo2> decode_tpdo2(const Frame& f) noexcept;  // 6 bytes at least

}  // namespace vdc::canopen::cia402
