// Fixed-point and float32 field coding with saturation that never wraps (docs/protocol.md §4.2).
#pragma once
#include <cstdint>

#include "vdcbus/protocol/config.hpp"
#include "vdcbus/protocol/error.hpp"

namespace vdc::proto {

constexpr std::int32_t kMaxCode16 = 32767;
constexpr std::int32_t kMaxCode24 = 8388607;

// code = round(v / full_scale · max_code), clamped to ±max_code; NaN → 0. Each clamp adds
// one to `saturated`.
std::int32_t quantize(double v, double full_scale, std::int32_t max_code, std::uint32_t& saturated);
constexpr double dequantize(std::int32_t code, double full_scale, std::int32_t max_code) {
    return static_cast<double>(code) * full_scale / static_cast<double>(max_code);
}
// One quantization step: the decoded value is within step/2 of an in-range input.
constexpr double quantization_step(double full_scale, std::int32_t max_code) { return full_scale / max_code; }

// float32 with the same rule: beyond ±FLT_MAX (or ±inf) → ±FLT_MAX, NaN → 0, counted.
float to_wire_f32(double v, std::uint32_t& saturated);

// Every scale finite and > 0.
bool scales_valid(const WireScales& s);
// The name of the first invalid scale (as in the robot file's `protocol: scales:` keys), or
// nullptr when all are valid: lets a loader say which key is out of range.
const char* invalid_scale(const WireScales& s);
Error validate(const ProtocolConfig& cfg);

}  // namespace vdc::proto
