// correction 3 of docs/vdc-math.md: in the compact16 profile q̇_k (master) and d/dt V_r, q̈_kr (module)
// are re-created from quantised samples. A difference quotient of a 16-bit value is noisy,
// so it goes through a second-order low-pass (critically damped, discretised with the
// bilinear transform). Pure: the caller passes Δt; no clock.
#pragma once
#include <cmath>

namespace vdc {

class FilteredDerivative {
public:
    // cutoff_hz: corner of the low-pass; dt: sample period. Both > 0, cutoff < 1/(2 dt).
    FilteredDerivative(double cutoff_hz = 100.0, double dt = 1e-3) { configure(cutoff_hz, dt); }

    void configure(double cutoff_hz, double dt) {
        dt_ = dt;
        // Bilinear transform of w²/(s² + 2ζ w s + w²), ζ = 1, with pre-warping.
        const double w = 2.0 / dt * std::tan(M_PI * cutoff_hz * dt);
        const double k = 2.0 / dt;
        const double a0 = k * k + 2.0 * w * k + w * w;
        b0_ = w * w / a0;
        b1_ = 2.0 * b0_;
        b2_ = b0_;
        a1_ = (2.0 * w * w - 2.0 * k * k) / a0;
        a2_ = (k * k - 2.0 * w * k + w * w) / a0;
        reset();
    }

    void reset() { primed_ = false; x1_ = x2_ = y1_ = y2_ = last_ = 0.0; }

    // Feed one sample, get the filtered derivative. The first sample gives 0 (no history).
    double update(double sample) {
        if (!primed_) {
            primed_ = true;
            last_ = sample;
            return 0.0;
        }
        const double raw = (sample - last_) / dt_;
        last_ = sample;
        const double y = b0_ * raw + b1_ * x1_ + b2_ * x2_ - a1_ * y1_ - a2_ * y2_;
        x2_ = x1_;
        x1_ = raw;
        y2_ = y1_;
        y1_ = y;
        return y;
    }

private:
    double dt_ = 1e-3;
    double b0_ = 0, b1_ = 0, b2_ = 0, a1_ = 0, a2_ = 0;
    double x1_ = 0, x2_ = 0, y1_ = 0, y2_ = 0, last_ = 0;
    bool primed_ = false;
};

}  // namespace vdc
