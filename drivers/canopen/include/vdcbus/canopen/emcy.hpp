// Emergency messages (CiA 301, 7.2.7; codes of CiA 301 table 21 and CiA 402): COB-ID 0x080 +
// node, 8 bytes: error code (16 bit), error register (object 0x1001), 5 manufacturer bytes.
// Error code 0x0000 ("error reset or no error") says the device's errors are gone.
#pragma once
#include <array>
#include <cstdint>
#include <optional>
#include <string>

#include "vdcbus/canopen/frame.hpp"

namespace vdc::canopen {

namespace emcy_code {
inline constexpr std::uint16_t error_reset = 0x0000;
inline constexpr std::uint16_t generic = 0x1000;
inline constexpr std::uint16_t current = 0x2000;
inline constexpr std::uint16_t continuous_over_current = 0x2310;
inline constexpr std::uint16_t short_circuit = 0x2320;
inline constexpr std::uint16_t voltage = 0x3000;
inline constexpr std::uint16_t dc_link_over_voltage = 0x3210;
inline constexpr std::uint16_t dc_link_under_voltage = 0x3220;
inline constexpr std::uint16_t temperature = 0x4000;
inline constexpr std::uint16_t drive_temperature = 0x4310;
inline constexpr std::uint16_t motor_temperature = 0x4410;
inline constexpr std::uint16_t device_hardware = 0x5000;
inline constexpr std::uint16_t software = 0x6000;
inline constexpr std::uint16_t additional_modules = 0x7000;
inline constexpr std::uint16_t sensor = 0x7300;
inline constexpr std::uint16_t incremental_sensor_1 = 0x7305;  // the encoder
inline constexpr std::uint16_t monitoring = 0x8000;
inline constexpr std::uint16_t communication = 0x8100;
inline constexpr std::uint16_t can_overrun = 0x8110;
inline constexpr std::uint16_t can_error_passive = 0x8120;
inline constexpr std::uint16_t heartbeat_error = 0x8130;  // life guard or heartbeat error
inline constexpr std::uint16_t can_bus_off_recovered = 0x8140;
inline constexpr std::uint16_t protocol_error = 0x8200;
inline constexpr std::uint16_t pdo_length = 0x8210;  // PDO not processed due to length error
inline constexpr std::uint16_t torque_control = 0x8300;
inline constexpr std::uint16_t excess_torque = 0x8311;
inline constexpr std::uint16_t velocity_control = 0x8400;
inline constexpr std::uint16_t position_control = 0x8500;
inline constexpr std::uint16_t following_error = 0x8611;
inline constexpr std::uint16_t reference_limit = 0x8612;
inline constexpr std::uint16_t external = 0x9000;
inline constexpr std::uint16_t additional_functions = 0xF000;
inline constexpr std::uint16_t device_specific = 0xFF00;
}  // namespace emcy_code

// Bits of the error register (object 0x1001).
namespace error_register {
inline constexpr std::uint8_t generic = 0x01;
inline constexpr std::uint8_t current = 0x02;
inline constexpr std::uint8_t voltage = 0x04;
inline constexpr std::uint8_t temperature = 0x08;
inline constexpr std::uint8_t communication = 0x10;
inline constexpr std::uint8_t device_profile = 0x20;
inline constexpr std::uint8_t manufacturer = 0x80;
}  // namespace error_register

struct Emcy {
    std::uint16_t error_code = 0;
    std::uint8_t error_register = 0;
    std::array<std::uint8_t, 5> manufacturer{};
    friend bool operator==(const Emcy&, const Emcy&) = default;
};

Frame emcy_frame(std::uint8_t node, const Emcy& e);
// An EMCY frame (COB-ID 0x081..0x0FF) of any node; short frames read as zeros past their end
// (at least the two code bytes must be there).
std::optional<Emcy> decode_emcy(const Frame& f) noexcept;

// The text of a code: the specific entry if the tables have it ("excess torque"), else its
// class ("current", "temperature", "monitoring: communication", ...).
const char* emcy_code_text(std::uint16_t code) noexcept;
// The error register bits a device sets with a code (its class, plus generic).
std::uint8_t error_register_for(std::uint16_t code) noexcept;
// "0x8311 excess torque (register 0x03, manufacturer 00 00 00 00 00)".
std::string describe_emcy(const Emcy& e);

}  // namespace vdc::canopen
