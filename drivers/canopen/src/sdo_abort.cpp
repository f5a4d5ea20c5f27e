#include "vdcbus/canopen/sdo_abort.hpp"

#include <cstdio>

namespace vdc::canopen {

const char* abort_code_text(AbortCode code) noexcept {
    switch (code) {
        case abort_code::none: return "no abort";
        case abort_code::toggle_bit: return "toggle bit not alternated";
        case abort_code::timeout: return "SDO protocol timed out";
        case abort_code::command_specifier: return "client/server command specifier not valid or unknown";
        case abort_code::block_size: return "invalid block size (block mode only)";
        case abort_code::sequence_number: return "invalid sequence number (block mode only)";
        case abort_code::crc: return "CRC error (block mode only)";
        case abort_code::out_of_memory: return "out of memory";
        case abort_code::unsupported_access: return "unsupported access to an object";
        case abort_code::read_write_only: return "attempt to read a write only object";
        case abort_code::write_read_only: return "attempt to write a read only object";
        case abort_code::no_object: return "object does not exist in the object dictionary";
        case abort_code::not_mappable: return "object cannot be mapped to the PDO";
        case abort_code::pdo_length:
            return "the number and length of the objects to be mapped would exceed PDO length";
        case abort_code::parameter_incompatible: return "general parameter incompatibility reason";
        case abort_code::internal_incompatible: return "general internal incompatibility in the device";
        case abort_code::hardware: return "access failed due to a hardware error";
        case abort_code::length_mismatch:
            return "data type does not match, length of service parameter does not match";
        case abort_code::length_too_high: return "data type does not match, length of service parameter too high";
        case abort_code::length_too_low: return "data type does not match, length of service parameter too low";
        case abort_code::no_sub_index: return "sub-index does not exist";
        case abort_code::invalid_value: return "invalid value for parameter (download only)";
        case abort_code::value_too_high: return "value of parameter written too high (download only)";
        case abort_code::value_too_low: return "value of parameter written too low (download only)";
        case abort_code::max_below_min: return "maximum value is less than minimum value";
        case abort_code::no_sdo_connection: return "resource not available: SDO connection";
        case abort_code::general: return "general error";
        case abort_code::data_transfer: return "data cannot be transferred or stored to the application";
        case abort_code::local_control:
            return "data cannot be transferred or stored to the application because of local control";
        case abort_code::device_state:
            return "data cannot be transferred or stored to the application because of the present device state";
        case abort_code::no_dictionary:
            return "object dictionary dynamic generation fails or no object dictionary is present";
        case abort_code::no_data: return "no data available";
        default: return "unknown abort code";
    }
}

std::string describe_abort(AbortCode code) {
    char hex[16];
    std::snprintf(hex, sizeof hex, "0x%08X ", code);
    return hex + std::string(abort_code_text(code));
}

}  // namespace vdc::canopen
