// An incremental encoder as a drive reports it: the position in whole counts, and the velocity
// as the backward difference of successive reported positions over the control period (no
// filter: a drive without a velocity sensor, so the velocity is quantised to one count per
// period). Pure state, no I/O.
#pragma once
#include <cmath>

namespace vdc::drv {

// The position in whole counts of `step` rad (round to nearest; step 0 = exact).
inline double quantise(double position, double step) noexcept {
    return step > 0.0 ? std::nearbyint(position / step) * step : position;
}

class EncoderModel {
public:
    EncoderModel() = default;
    EncoderModel(double step, double period_s) noexcept : step_(step), period_(period_s) {}
    // The first sample: nothing to difference against, so the velocity reads 0.
    void reset(double sensed_position) noexcept {
        last_ = quantise(sensed_position, step_);
        velocity_ = 0.0;
    }
    // One control period later: `sensed_position` (true position plus any noise) is quantised;
    // the velocity is (p_c − p_{c−1}) / T.
    void sample(double sensed_position) noexcept {
        const double p = quantise(sensed_position, step_);
        velocity_ = (p - last_) / period_;
        last_ = p;
    }
    double position() const noexcept { return last_; }
    double velocity() const noexcept { return velocity_; }
    double step() const noexcept { return step_; }

private:
    double step_ = 0.0;
    double period_ = 1e-3;
    double last_ = 0.0;
    double velocity_ = 0.0;
};

}  // namespace vdc::drv
