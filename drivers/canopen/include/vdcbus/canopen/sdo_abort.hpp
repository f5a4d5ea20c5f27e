// SDO abort codes (CiA 301, 7.2.4.3.17) and their text. A transfer that fails on either side
// ends with one of these; the client reports it, the server answers with it.
#pragma once
#include <cstdint>
#include <string>

namespace vdc::canopen {

using AbortCode = std::uint32_t;  // 0 = no abort

namespace abort_code {
inline constexpr AbortCode none = 0;
inline constexpr AbortCode toggle_bit = 0x05030000;
inline constexpr AbortCode timeout = 0x05040000;
inline constexpr AbortCode command_specifier = 0x05040001;
inline constexpr AbortCode block_size = 0x05040002;
inline constexpr AbortCode sequence_number = 0x05040003;
inline constexpr AbortCode crc = 0x05040004;
inline constexpr AbortCode out_of_memory = 0x05040005;
inline constexpr AbortCode unsupported_access = 0x06010000;
inline constexpr AbortCode read_write_only = 0x06010001;
inline constexpr AbortCode write_read_only = 0x06010002;
inline constexpr AbortCode no_object = 0x06020000;
inline constexpr AbortCode not_mappable = 0x06040041;
inline constexpr AbortCode pdo_length = 0x06040042;
inline constexpr AbortCode parameter_incompatible = 0x06040043;
inline constexpr AbortCode internal_incompatible = 0x06040047;
inline constexpr AbortCode hardware = 0x06060000;
inline constexpr AbortCode length_mismatch = 0x06070010;
inline constexpr AbortCode length_too_high = 0x06070012;
inline constexpr AbortCode length_too_low = 0x06070013;
inline constexpr AbortCode no_sub_index = 0x06090011;
inline constexpr AbortCode invalid_value = 0x06090030;
inline constexpr AbortCode value_too_high = 0x06090031;
inline constexpr AbortCode value_too_low = 0x06090032;
inline constexpr AbortCode max_below_min = 0x06090036;
inline constexpr AbortCode no_sdo_connection = 0x060A0023;
inline constexpr AbortCode general = 0x08000000;
inline constexpr AbortCode data_transfer = 0x08000020;
inline constexpr AbortCode local_control = 0x08000021;
inline constexpr AbortCode device_state = 0x08000022;
inline constexpr AbortCode no_dictionary = 0x08000023;
inline constexpr AbortCode no_data = 0x08000024;
}  // namespace abort_code

// The CiA 301 text of an abort code ("object does not exist in the object dictionary"), or
// "unknown abort code" for a value outside the table.
const char* abort_code_text(AbortCode code) noexcept;

// "0x06020000 object does not exist in the object dictionary": for error messages.
std::string describe_abort(AbortCode code);

}  // namespace vdc::canopen
