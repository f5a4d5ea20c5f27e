// The P function of seed eqs. 15, 16, 23 (defined in Zhu & De Schutter 1999), discretised:
//   d/dt θ̂ = ρ s κ,  κ = 0 if (θ̂ ≤ θ⁻ and s ≤ 0) or (θ̂ ≥ θ⁺ and s ≥ 0), else 1.
// One explicit Euler step followed by a clamp gives exactly that: the estimate never leaves
// [θ⁻, θ⁺] and rests on a bound only while s pushes outward.
#pragma once
#include <algorithm>

#include "vdcbus/core/types.hpp"

namespace vdc {

template <int N>
struct ParameterBounds {
    Eigen::Matrix<double, N, 1> lower;
    Eigen::Matrix<double, N, 1> upper;
    Eigen::Matrix<double, N, 1> update_gain;  // ρ_γ ≥ 0; 0 freezes that parameter
};

template <int N>
void p_function_update(Eigen::Matrix<double, N, 1>& estimate, const Eigen::Matrix<double, N, 1>& s,
                       const ParameterBounds<N>& bounds, double dt) {
    for (int i = 0; i < N; ++i) {
        const double next = estimate(i) + bounds.update_gain(i) * s(i) * dt;
        estimate(i) = std::clamp(next, bounds.lower(i), bounds.upper(i));
    }
}

// Bounds θ⁻, θ⁺ around an initial estimate: θ̂(0) ∓ fraction·max(|θ̂(0)|, floor_γ). The floor
// keeps parameters that are nominally zero (a centred com, no products of inertia) adaptable.
template <int N>
ParameterBounds<N> bounds_around(const Eigen::Matrix<double, N, 1>& initial,
                                 const Eigen::Matrix<double, N, 1>& floor, double fraction,
                                 double update_gain) {
    ParameterBounds<N> b;
    const Eigen::Matrix<double, N, 1> half = fraction * initial.cwiseAbs().cwiseMax(floor);
    b.lower = initial - half;
    b.upper = initial + half;
    b.update_gain.setConstant(update_gain);
    return b;
}

}  // namespace vdc
