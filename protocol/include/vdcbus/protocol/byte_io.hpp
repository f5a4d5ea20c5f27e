// Big-endian (network order) cursors over a span. Bounds-checked: a write or read past the
// end sets `overflow` and does nothing, so a codec can check once at the end.
#pragma once
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <span>

namespace vdc::proto::detail {

struct Writer {
    std::span<std::uint8_t> buf;
    std::size_t pos = 0;
    bool overflow = false;

    bool room(std::size_t n) {
        if (overflow || buf.size() - pos < n) { overflow = true; return false; }
        return true;
    }
    void u8(std::uint8_t v) { if (room(1)) buf[pos++] = v; }
    void u16(std::uint16_t v) { if (room(2)) { buf[pos++] = std::uint8_t(v >> 8); buf[pos++] = std::uint8_t(v); } }
    void u24(std::uint32_t v) {
        if (room(3)) { buf[pos++] = std::uint8_t(v >> 16); buf[pos++] = std::uint8_t(v >> 8); buf[pos++] = std::uint8_t(v); }
    }
    void u32(std::uint32_t v) { u16(std::uint16_t(v >> 16)); u16(std::uint16_t(v)); }
    void u64(std::uint64_t v) { u32(std::uint32_t(v >> 32)); u32(std::uint32_t(v)); }
    void i16(std::int16_t v) { u16(static_cast<std::uint16_t>(v)); }
    void i24(std::int32_t v) { u24(static_cast<std::uint32_t>(v) & 0xFFFFFFu); }
    void f32(float v) { std::uint32_t b; std::memcpy(&b, &v, 4); u32(b); }
    void f64(double v) { std::uint64_t b; std::memcpy(&b, &v, 8); u64(b); }
    void bytes(std::span<const std::uint8_t> s) {
        if (room(s.size()) && !s.empty()) { std::memcpy(buf.data() + pos, s.data(), s.size()); pos += s.size(); }
    }
    void zeros(std::size_t n) { if (room(n)) { std::memset(buf.data() + pos, 0, n); pos += n; } }
};

struct Reader {
    std::span<const std::uint8_t> buf;
    std::size_t pos = 0;
    bool overflow = false;

    bool have(std::size_t n) {
        if (overflow || buf.size() - pos < n) { overflow = true; return false; }
        return true;
    }
    std::uint8_t u8() { return have(1) ? buf[pos++] : 0; }
    std::uint16_t u16() {
        if (!have(2)) return 0;
        const auto v = std::uint16_t((buf[pos] << 8) | buf[pos + 1]);
        pos += 2;
        return v;
    }
    std::uint32_t u24() {
        if (!have(3)) return 0;
        const std::uint32_t v = (std::uint32_t(buf[pos]) << 16) | (std::uint32_t(buf[pos + 1]) << 8) | buf[pos + 2];
        pos += 3;
        return v;
    }
    std::uint32_t u32() { const std::uint32_t hi = u16(); return (hi << 16) | u16(); }
    std::uint64_t u64() { const std::uint64_t hi = u32(); return (hi << 32) | u32(); }
    std::int16_t i16() { return static_cast<std::int16_t>(u16()); }
    std::int32_t i24() {
        const std::uint32_t v = u24();
        return (v & 0x800000u) ? static_cast<std::int32_t>(v | 0xFF000000u) : static_cast<std::int32_t>(v);
    }
    float f32() { const std::uint32_t b = u32(); float v; std::memcpy(&v, &b, 4); return v; }
    double f64() { const std::uint64_t b = u64(); double v; std::memcpy(&v, &b, 8); return v; }
    std::span<const std::uint8_t> bytes(std::size_t n) {
        if (!have(n)) return {};
        auto s = buf.subspan(pos, n);
        pos += n;
        return s;
    }
};

}  // namespace vdc::proto::detail
