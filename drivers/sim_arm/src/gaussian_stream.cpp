#include "vdcbus/drivers/gaussian_stream.hpp"

#include <cmath>
#include <numbers>

namespace vdc::drv {
namespace {

std::uint64_t mix(std::uint64_t z) noexcept {
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}

}  // namespace

// The stream's start: the seed, the effect and the joint each through the splitmix64 finaliser
// in turn, so neighbouring seeds, effects and joints give unrelated sequences.
GaussianStream::GaussianStream(std::uint64_t seed, NoiseStream effect, int joint) noexcept
    : state_(mix(mix(mix(seed) ^ static_cast<std::uint64_t>(effect)) + static_cast<std::uint64_t>(joint))) {}

std::uint64_t GaussianStream::bits() noexcept { return mix(state_ += 0x9E3779B97F4A7C15ull); }

double GaussianStream::next() noexcept {
    if (has_spare_) {
        has_spare_ = false;
        return spare_;
    }
    // u1 in (0, 1] so the logarithm is finite; u2 in [0, 1).
    const double u1 = (static_cast<double>(bits() >> 11) + 1.0) * 0x1.0p-53;
    const double u2 = static_cast<double>(bits() >> 11) * 0x1.0p-53;
    const double r = std::sqrt(-2.0 * std::log(u1));
    const double a = 2.0 * std::numbers::pi * u2;
    spare_ = r * std::sin(a);
    has_spare_ = true;
    return r * std::cos(a);
}

}  // namespace vdc::drv
