// One classic CAN frame as the CANopen core sees it, and the little-endian field access every
// CANopen service uses (CiA 301: all multi-byte values are sent least significant byte first).
// The core never touches a socket: the edge copies Frame to and from struct can_frame.
#pragma once
#include <array>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <span>

namespace vdc::canopen {

inline constexpr std::size_t kFrameData = 8;  // classic CAN, 1 Mbit/s: CiA 301 uses 8 bytes at most

struct Frame {
    std::uint32_t id = 0;  // 11-bit COB-ID
    std::uint8_t len = 0;  // 0..8
    std::array<std::uint8_t, kFrameData> data{};

    std::span<const std::uint8_t> payload() const noexcept { return {data.data(), len}; }
    friend bool operator==(const Frame& a, const Frame& b) noexcept {
        return a.id == b.id && a.len == b.len && std::memcmp(a.data.data(), b.data.data(), a.len) == 0;
    }
};

// Build a frame from bytes (at most 8 are taken).
inline Frame make_frame(std::uint32_t id, std::initializer_list<std::uint8_t> bytes) noexcept {
    Frame f;
    f.id = id;
    for (std::uint8_t b : bytes) {
        if (f.len == kFrameData) break;
        f.data[f.len++] = b;
    }
    return f;
}

inline std::uint16_t get_u16(const std::uint8_t* p) noexcept {
    return static_cast<std::uint16_t>(p[0] | (p[1] << 8));
}
inline std::uint32_t get_u32(const std::uint8_t* p) noexcept {
    return static_cast<std::uint32_t>(p[0]) | (static_cast<std::uint32_t>(p[1]) << 8) |
           (static_cast<std::uint32_t>(p[2]) << 16) | (static_cast<std::uint32_t>(p[3]) << 24);
}
inline void put_u16(std::uint8_t* p, std::uint16_t v) noexcept {
    p[0] = static_cast<std::uint8_t>(v);
    p[1] = static_cast<std::uint8_t>(v >> 8);
}
inline void put_u32(std::uint8_t* p, std::uint32_t v) noexcept {
    for (int i = 0; i < 4; ++i) p[i] = static_cast<std::uint8_t>(v >> (8 * i));
}

// Up to 4 bytes, little-endian, as an unsigned value (an expedited SDO's data field).
inline std::uint32_t get_le(std::span<const std::uint8_t> bytes) noexcept {
    std::uint32_t v = 0;
    for (std::size_t i = 0; i < bytes.size() && i < 4; ++i) v |= static_cast<std::uint32_t>(bytes[i]) << (8 * i);
    return v;
}

}  // namespace vdc::canopen
