#include "vdcbus/canopen/emcy.hpp"

#include <cstdio>

#include "vdcbus/canopen/cob_id.hpp"

namespace vdc::canopen {

Frame emcy_frame(std::uint8_t node, const Emcy& e) {
    Frame f;
    f.id = cob::emcy(node);
    f.len = 8;
    put_u16(&f.data[0], e.error_code);
    f.data[2] = e.error_register;
    for (int i = 0; i < 5; ++i) f.data[3 + i] = e.manufacturer[i];
    return f;
}

std::optional<Emcy> decode_emcy(const Frame& f) noexcept {
    if ((f.id & 0x780) != cob::emcy_base || (f.id & 0x7F) == 0 || f.id > 0x7FF || f.len < 2) return std::nullopt;
    std::array<std::uint8_t, 8> d{};
    for (std::size_t i = 0; i < f.len; ++i) d[i] = f.data[i];
    Emcy e;
    e.error_code = get_u16(d.data());
    e.error_register = d[2];
    for (int i = 0; i < 5; ++i) e.manufacturer[i] = d[3 + i];
    return e;
}

const char* emcy_code_text(std::uint16_t code) noexcept {
    switch (code) {
        case emcy_code::error_reset: return "error reset or no error";
        case emcy_code::continuous_over_current: return "continuous over current";
        case emcy_code::short_circuit: return "short circuit / earth leakage";
        case emcy_code::dc_link_over_voltage: return "DC link over-voltage";
        case emcy_code::dc_link_under_voltage: return "DC link under-voltage";
        case emcy_code::drive_temperature: return "excess temperature of the drive";
        case emcy_code::motor_temperature: return "excess temperature of the motor";
        case emcy_code::incremental_sensor_1: return "incremental sensor 1 fault (encoder)";
        case emcy_code::can_overrun: return "CAN overrun (objects lost)";
        case emcy_code::can_error_passive: return "CAN in error passive mode";
        case emcy_code::heartbeat_error: return "life guard error or heartbeat error";
        case emcy_code::can_bus_off_recovered: return "recovered from bus off";
        case emcy_code::pdo_length: return "PDO not processed due to length error";
        case emcy_code::excess_torque: return "excess torque";
        case emcy_code::following_error: return "following error";
        case emcy_code::reference_limit: return "reference limit";
        default: break;
    }
    switch (code & 0xFF00) {
        case 0x8100: return "monitoring: communication";
        case 0x8200: return "monitoring: protocol error";
        case 0x8300: return "monitoring: torque control";
        case 0x8400: return "monitoring: velocity speed controller";
        case 0x8500: return "monitoring: position controller";
        case 0x8600: return "monitoring: positioning controller";
        case 0x7300: return "additional modules: sensor";
        case 0xFF00: return "device specific";
        default: break;
    }
    switch (code & 0xF000) {
        case 0x1000: return "generic error";
        case 0x2000: return "current";
        case 0x3000: return "voltage";
        case 0x4000: return "temperature";
        case 0x5000: return "device hardware";
        case 0x6000: return "device software";
        case 0x7000: return "additional modules";
        case 0x8000: return "monitoring";
        case 0x9000: return "external error";
        case 0xF000: return "additional functions";
        default: return "unknown error code";
    }
}

std::uint8_t error_register_for(std::uint16_t code) noexcept {
    if (code == emcy_code::error_reset) return 0;
    std::uint8_t r = error_register::generic;
    switch (code & 0xF000) {
        case 0x2000: r |= error_register::current; break;
        case 0x3000: r |= error_register::voltage; break;
        case 0x4000: r |= error_register::temperature; break;
        case 0x8000:
            if ((code & 0xFF00) == 0x8100) r |= error_register::communication;
            else r |= error_register::device_profile;
            break;
        case 0xF000: r |= error_register::manufacturer; break;
        default: break;
    }
    return r;
}

std::string describe_emcy(const Emcy& e) {
    char s[160];
    std::snprintf(s, sizeof s, "0x%04X %s (register 0x%02X, manufacturer %02X %02X %02X %02X %02X)", e.error_code,
                  emcy_code_text(e.error_code), e.error_register, e.manufacturer[0], e.manufacturer[1],
                  e.manufacturer[2], e.manufacturer[3], e.manufacturer[4]);
    return s;
}

}  // namespace vdc::canopen
