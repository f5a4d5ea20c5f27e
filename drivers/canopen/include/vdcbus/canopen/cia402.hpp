// CiA 402 (IEC 61800-7-201) drive profile: the objects this project uses, the controlword
// commands and the power state machine's states as the statusword shows them.
#pragma once
#include <cstdint>

namespace vdc::canopen::cia402 {

// Device type (0x1000): profile 402 in the low 16 bits; 0x0002 in the high bits = servo drive.
inline constexpr std::uint32_t device_type_servo = 0x00020192;
inline constexpr std::uint16_t profile_number = 402;

namespace obj {
inline constexpr std::uint16_t error_code = 0x603F;            // UNSIGNED16, last error code
inline constexpr std::uint16_t controlword = 0x6040;           // UNSIGNED16
inline constexpr std::uint16_t statusword = 0x6041;            // UNSIGNED16
inline constexpr std::uint16_t quick_stop_option = 0x605A;     // INTEGER16
inline constexpr std::uint16_t modes_of_operation = 0x6060;    // INTEGER8
inline constexpr std::uint16_t modes_display = 0x6061;         // INTEGER8
inline constexpr std::uint16_t position_actual = 0x6064;       // INTEGER32, increments
inline constexpr std::uint16_t velocity_actual = 0x606C;       // INTEGER32, increments/s
inline constexpr std::uint16_t target_torque = 0x6071;         // INTEGER16, per mille of rated torque
inline constexpr std::uint16_t max_torque = 0x6072;            // UNSIGNED16, per mille of rated torque
inline constexpr std::uint16_t motor_rated_torque = 0x6076;    // UNSIGNED32, mN·m
inline constexpr std::uint16_t torque_actual = 0x6077;         // INTEGER16, per mille of rated torque
inline constexpr std::uint16_t encoder_resolution = 0x608F;    // sub 1 increments, sub 2 motor revolutions
inline constexpr std::uint16_t gear_ratio = 0x6091;            // sub 1 motor revolutions, sub 2 shaft revolutions
inline constexpr std::uint16_t supported_modes = 0x6502;       // UNSIGNED32, bit 9 = cst
}  // namespace obj

// Modes of operation (0x6060 / 0x6061).
inline constexpr std::int8_t mode_cyclic_synchronous_position = 8;
inline constexpr std::int8_t mode_cyclic_synchronous_velocity = 9;
inline constexpr std::int8_t mode_cyclic_synchronous_torque = 10;
inline constexpr std::uint32_t supported_mode_cst = 1u << 9;

// Controlword bits and the commands of the power state machine (CiA 402, 6.3.1).
namespace cw {
inline constexpr std::uint16_t switch_on = 1u << 0;
inline constexpr std::uint16_t enable_voltage = 1u << 1;
inline constexpr std::uint16_t quick_stop = 1u << 2;  // active low: 0 = quick stop
inline constexpr std::uint16_t enable_operation = 1u << 3;
inline constexpr std::uint16_t fault_reset = 1u << 7;  // on its rising edge
inline constexpr std::uint16_t halt = 1u << 8;

inline constexpr std::uint16_t cmd_shutdown = 0x0006;
inline constexpr std::uint16_t cmd_switch_on = 0x0007;
inline constexpr std::uint16_t cmd_disable_operation = 0x0007;
inline constexpr std::uint16_t cmd_enable_operation = 0x000F;  // also "switch on + enable operation"
inline constexpr std::uint16_t cmd_quick_stop = 0x0002;
inline constexpr std::uint16_t cmd_disable_voltage = 0x0000;
inline constexpr std::uint16_t cmd_fault_reset = 0x0080;
}  // namespace cw

// Statusword bits (CiA 402, 6.3.2).
namespace sw {
inline constexpr std::uint16_t ready_to_switch_on = 1u << 0;
inline constexpr std::uint16_t switched_on = 1u << 1;
inline constexpr std::uint16_t operation_enabled = 1u << 2;
inline constexpr std::uint16_t fault = 1u << 3;
inline constexpr std::uint16_t voltage_enabled = 1u << 4;
inline constexpr std::uint16_t quick_stop = 1u << 5;  // 0 = quick stop active
inline constexpr std::uint16_t switch_on_disabled = 1u << 6;
inline constexpr std::uint16_t warning = 1u << 7;
inline constexpr std::uint16_t remote = 1u << 9;
inline constexpr std::uint16_t target_reached = 1u << 10;
inline constexpr std::uint16_t internal_limit = 1u << 11;
inline constexpr std::uint16_t drive_follows_command = 1u << 12;  // cyclic synchronous modes
inline constexpr std::uint16_t mask_short = 0x004F;  // states told apart without bit 5
inline constexpr std::uint16_t mask_long = 0x006F;
}  // namespace sw

enum class State : std::uint8_t {
    not_ready_to_switch_on,
    switch_on_disabled,
    ready_to_switch_on,
    switched_on,
    operation_enabled,
    quick_stop_active,
    fault_reaction_active,
    fault,
    unknown,  // a statusword that matches no state
};
const char* to_string(State s) noexcept;

// The state a statusword reports (masks 0x004F / 0x006F).
constexpr State decode_state(std::uint16_t statusword) noexcept {
    switch (statusword & sw::mask_short) {
        case 0x0000: return State::not_ready_to_switch_on;
        case 0x0040: return State::switch_on_disabled;
        case 0x000F: return State::fault_reaction_active;
        case 0x0008: return State::fault;
        default: break;
    }
    switch (statusword & sw::mask_long) {
        case 0x0021: return State::ready_to_switch_on;
        case 0x0023: return State::switched_on;
        case 0x0027: return State::operation_enabled;
        case 0x0007: return State::quick_stop_active;
        default: return State::unknown;
    }
}

// The state bits a device shows for a state (bits 0-6; voltage enabled where the power stage
// is on, quick stop = 1 where no quick stop is active).
constexpr std::uint16_t state_bits(State s) noexcept {
    switch (s) {
        case State::not_ready_to_switch_on: return 0x0000;
        case State::switch_on_disabled: return 0x0040;
        case State::ready_to_switch_on: return 0x0031;
        case State::switched_on: return 0x0033;
        case State::operation_enabled: return 0x0037;
        case State::quick_stop_active: return 0x0017;
        case State::fault_reaction_active: return 0x001F;
        case State::fault: return 0x0008;
        case State::unknown: return 0x0000;
    }
    return 0;
}

}  // namespace vdc::canopen::cia402
