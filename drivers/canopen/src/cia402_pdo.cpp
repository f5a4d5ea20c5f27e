#include "vdcbus/canopen/cia402_pdo.hpp"

#include "vdcbus/canopen/cia402.hpp"
#include "vdcbus/canopen/cob_id.hpp"

namespace vdc::canopen::cia402 {

PdoConfig rpdo1_config(std::uint8_t node) {
    return {PdoDirection::rpdo, 1, cob::rpdo(1, node), kTransmissionEvent,
            {{obj::controlword, 0, 16}, {obj::target_torque, 0, 16}}};
}
PdoConfig tpdo1_config(std::uint8_t node) {
    return {PdoDirection::tpdo, 1, cob::tpdo(1, node), kTransmissionSyncEvery,
            {{obj::statusword, 0, 16}, {obj::position_actual, 0, 32}}};
}
PdoConfig tpdo2_config(std::uint8_t node) {
    return {PdoDirection::tpdo, 2, cob::tpdo(2, node), kTransmissionSyncEvery,
            {{obj::velocity_actual, 0, 32}, {obj::torque_actual, 0, 16}}};
}

Frame encode(std::uint8_t node, const Rpdo1& p) noexcept {
    Frame f;
    f.id = cob::rpdo(1, node);
    f.len = 4;
    put_u16(&f.data[0], p.controlword);
    put_u16(&f.data[2], static_cast<std::uint16_t>(p.target_torque));
    return f;
}
std::optional<Rpdo1> decode_rpdo1(const Frame& f) noexcept {
    if (f.len < 4) return std::nullopt;
    return Rpdo1{get_u16(&f.data[0]), static_cast<std::int16_t>(get_u16(&f.data[2]))};
}
Frame encode(std::uint8_t node, const Tpdo1& p) noexcept {
    Frame f;
    f.id = cob::tpdo(1, node);
    f.len = 6;
    put_u16(&f.data[0], p.statusword);
    put_u32(&f.data[2], static_cast<std::uint32_t>(p.position));
    return f;
}
std::optional<Tpdo1> decode_tpdo1(const Frame& f) noexcept {
    if (f.len < 6) return std::nullopt;
    return Tpdo1{get_u16(&f.data[0]), static_cast<std::int32_t>(get_u32(&f.data[2]))};
}
Frame encode(std::uint8_t node, const Tpdo2& p) noexcept {
    Frame f;
    f.id = cob::tpdo(2, node);
    f.len = 6;
    put_u32(&f.data[0], static_cast<std::uint32_t>(p.velocity));
    put_u16(&f.data[4], static_cast<std::uint16_t>(p.torque));
    return f;
}
std::optional<Tpdo2> decode_tpdo2(const Frame& f) noexcept {
    if (f.len < 6) return std::nullopt;
    return Tpdo2{static_cast<std::int32_t>(get_u32(&f.data[0])), static_cast<std::int16_t>(get_u16(&f.data[4]))};
}

}  // namespace vdc::canopen::cia402
