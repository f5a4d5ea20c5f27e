// The bits of the SDO command byte (CiA 301, 7.2.4.3) that the client and the server share.
// Byte 0 of every SDO frame: command specifier in bits 5..7, then per service the toggle bit
// (4), the count of unused data bytes n, expedited (e) and size indicated (s) or last segment (c).
// Bytes 1..2: index, byte 3: sub-index (initiate and abort frames). SDO frames are always 8 bytes.
#pragma once
#include <cstdint>

#include "vdcbus/canopen/frame.hpp"
#include "vdcbus/canopen/sdo_abort.hpp"

namespace vdc::canopen::sdo {

// Client command specifiers (requests, COB-ID 0x600 + node).
inline constexpr std::uint8_t ccs_download_segment = 0;
inline constexpr std::uint8_t ccs_initiate_download = 1;
inline constexpr std::uint8_t ccs_initiate_upload = 2;
inline constexpr std::uint8_t ccs_upload_segment = 3;
inline constexpr std::uint8_t cs_abort = 4;  // either direction
inline constexpr std::uint8_t ccs_block_upload = 5;
inline constexpr std::uint8_t ccs_block_download = 6;
// Server command specifiers (responses, COB-ID 0x580 + node).
inline constexpr std::uint8_t scs_upload_segment = 0;
inline constexpr std::uint8_t scs_download_segment = 1;
inline constexpr std::uint8_t scs_initiate_upload = 2;
inline constexpr std::uint8_t scs_initiate_download = 3;

inline constexpr std::uint8_t toggle_bit = 0x10;
inline constexpr std::uint8_t expedited_bit = 0x02;
inline constexpr std::uint8_t size_bit = 0x01;
inline constexpr std::uint8_t last_segment_bit = 0x01;
inline constexpr std::size_t segment_data = 7;  // data bytes of one segment
inline constexpr std::size_t expedited_data = 4;

constexpr std::uint8_t command_specifier(const Frame& f) noexcept { return f.len ? f.data[0] >> 5 : 0xFF; }

// An 8-byte SDO frame with index and sub-index in bytes 1..3.
inline Frame sdo_frame(std::uint32_t id, std::uint8_t command, std::uint16_t index, std::uint8_t sub) noexcept {
    Frame f;
    f.id = id;
    f.len = 8;
    f.data[0] = command;
    put_u16(&f.data[1], index);
    f.data[3] = sub;
    return f;
}

inline Frame abort_frame(std::uint32_t id, std::uint16_t index, std::uint8_t sub, AbortCode code) noexcept {
    Frame f = sdo_frame(id, static_cast<std::uint8_t>(cs_abort << 5), index, sub);
    put_u32(&f.data[4], code);
    return f;
}

constexpr std::uint16_t frame_index(const Frame& f) noexcept {
    return static_cast<std::uint16_t>(f.data[1] | (f.data[2] << 8));
}
constexpr std::uint8_t frame_sub(const Frame& f) noexcept { return f.data[3]; }

}  // namespace vdc::canopen::sdo
