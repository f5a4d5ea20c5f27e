#include <gtest/gtest.h>

#include <cmath>

#include "vdcbus/core/signal_recreation.hpp"

using vdc::FilteredDerivative;

// d/dt sin(ωt) through the re-creation filter (100 Hz critically damped, 1 kHz): after the
// transient the error is the filter's delay, 2ζ/ω_c + Δt/2 ≈ 3.7 ms, times the slope of the
// derivative, ω² A ≈ 0.0395·A for a 1 Hz sine: bound 5 % of the derivative's amplitude.
TEST(FilteredDerivative, TracksTheDerivativeOfASine) {
    const double dt = 1e-3, w = 2 * M_PI * 1.0;
    FilteredDerivative f(100.0, dt);
    double worst = 0.0;
    for (int i = 0; i < 3000; ++i) {
        const double t = i * dt;
        const double y = f.update(std::sin(w * t));
        if (t > 0.5) worst = std::max(worst, std::abs(y - w * std::cos(w * t)));
    }
    EXPECT_LT(worst, 0.05 * w);
    EXPECT_GT(worst, 0.0);
}

// Unit DC gain: a ramp's derivative settles to the slope exactly.
TEST(FilteredDerivative, RampSettlesToItsSlope) {
    FilteredDerivative f(50.0, 1e-3);
    double y = 0;
    for (int i = 0; i < 2000; ++i) y = f.update(0.37 * i * 1e-3);
    EXPECT_NEAR(y, 0.37, 1e-9);
}

// Quantisation noise of one 16-bit step q is amplified to q/Δt by the raw quotient; the
// low-pass must cut it by at least 5x at 100 Hz corner.
TEST(FilteredDerivative, AttenuatesQuantisationNoise) {
    const double dt = 1e-3, step = 8.0 / 32767.0;
    FilteredDerivative f(100.0, dt);
    double rms = 0;
    int n = 0;
    for (int i = 0; i < 5000; ++i) {
        const double x = std::round(0.3 * std::sin(2 * M_PI * 0.5 * i * dt) / step) * step;
        const double y = f.update(x) - 0.3 * 2 * M_PI * 0.5 * std::cos(2 * M_PI * 0.5 * i * dt);
        if (i > 500) {
            rms += y * y;
            ++n;
        }
    }
    rms = std::sqrt(rms / n);
    EXPECT_LT(rms, 0.2 * step / dt);
}
