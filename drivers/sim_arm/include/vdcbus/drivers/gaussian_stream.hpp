// Reproducible Gaussian draws for the plant's noise: splitmix64 (as the perturbation uses) and
// the Box-Muller transform, written out here so the numbers do not depend on the standard
// library's distributions. Each effect and joint has its own stream, derived from
// (seed, effect, joint), so switching one effect on or off never shifts another's draws, and
// the perturbation (which draws from splitmix64(seed) directly) is unchanged by the plant.
#pragma once
#include <cstdint>

namespace vdc::drv {

// The effects that draw random numbers; the value is part of the stream's seed (documented in
// docs/sim-arm.md; never renumber one).
enum class NoiseStream : std::uint64_t { position = 1, torque = 2 };

class GaussianStream {
public:
    GaussianStream() = default;
    GaussianStream(std::uint64_t seed, NoiseStream effect, int joint) noexcept;
    // A standard normal draw (mean 0, σ 1).
    double next() noexcept;

private:
    std::uint64_t bits() noexcept;
    std::uint64_t state_ = 0;
    double spare_ = 0.0;
    bool has_spare_ = false;
};

}  // namespace vdc::drv
