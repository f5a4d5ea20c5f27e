// Why an encode or decode failed: one value per reason (docs/protocol.md §7).
#pragma once
#include <cstdint>
#include <string_view>

namespace vdc::proto {

enum class Error : std::uint8_t {
    ok = 0,
    short_buffer,      // fewer bytes than the header or than 16 + P + T + 4
    bad_version,       // header version != 1
    unknown_type,      // header type not in the table
    bad_profile,       // profile byte not 0/1, or not the configured one
    bad_tag,           // AUTH_TAG flag and tag_length disagree
    bad_length,        // payload length wrong for the type/profile/count
    bad_crc,           // CRC-32C mismatch
    wrong_type,        // a decoder was given another message type
    bad_module_count,  // first/count out of range
    bad_address,       // package address != expected, or address not usable
    not_addressed,     // the frame carries no package for this module
    bad_field,         // a management field out of range
    bad_ethertype,     // Ethernet header with another EtherType
    segment_out_of_order,
    segment_without_start,
    too_long,          // message longer than a segment count / slot allows
    no_slot,           // reassembler has no free slot
    buffer_too_small,  // encoder output span too small
    bad_config,        // a scale not finite and > 0
};

constexpr std::string_view to_string(Error e) {
    switch (e) {
        case Error::ok: return "ok";
        case Error::short_buffer: return "short_buffer";
        case Error::bad_version: return "bad_version";
        case Error::unknown_type: return "unknown_type";
        case Error::bad_profile: return "bad_profile";
        case Error::bad_tag: return "bad_tag";
        case Error::bad_length: return "bad_length";
        case Error::bad_crc: return "bad_crc";
        case Error::wrong_type: return "wrong_type";
        case Error::bad_module_count: return "bad_module_count";
        case Error::bad_address: return "bad_address";
        case Error::not_addressed: return "not_addressed";
        case Error::bad_field: return "bad_field";
        case Error::bad_ethertype: return "bad_ethertype";
        case Error::segment_out_of_order: return "segment_out_of_order";
        case Error::segment_without_start: return "segment_without_start";
        case Error::too_long: return "too_long";
        case Error::no_slot: return "no_slot";
        case Error::buffer_too_small: return "buffer_too_small";
        case Error::bad_config: return "bad_config";
    }
    return "unknown_error";
}

// A decoded value or the reason it could not be decoded (C++20 has no std::expected).
template <class T>
struct Decoded {
    T value{};
    Error error = Error::ok;
    bool ok() const { return error == Error::ok; }
};

// What an encoder wrote: message length in bytes and the number of clamped values.
struct Encoded {
    std::size_t length = 0;
    std::uint32_t saturated = 0;
    Error error = Error::ok;
    bool ok() const { return error == Error::ok; }
};

}  // namespace vdc::proto
