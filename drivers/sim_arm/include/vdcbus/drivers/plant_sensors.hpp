// What the arm's sensors report for each joint, from the true state (plant_effects.hpp):
//   position = quantise(θ + σ_q n_q, one count)      (θ: the encoder's shaft, see SimArm)
//   velocity = (position_c − position_{c−1}) / T     when the encoder or position noise is on
//              (a drive has no velocity sensor), else the true velocity
//   torque   = applied torque + σ_τ n_τ
// n_q, n_τ: standard normal draws from the joint's own position and torque streams
// (gaussian_stream.hpp). Allocates only in the constructor.
#pragma once
#include <vector>

#include "vdcbus/drivers/encoder_model.hpp"
#include "vdcbus/drivers/gaussian_stream.hpp"
#include "vdcbus/drivers/plant_effects.hpp"

namespace vdc::drv {

class PlantSensors {
public:
    PlantSensors() = default;
    PlantSensors(const PlantEffects& plant, int joints, double period_s);

    bool active() const noexcept { return active_; }
    // The first sample of a run (velocity 0: nothing to difference against), then one per period.
    void start(int k, double position, double velocity, double torque) noexcept;
    void sample(int k, double position, double velocity, double torque) noexcept;

    double position(int k) const noexcept { return encoder_[static_cast<std::size_t>(k)].position(); }
    double velocity(int k) const noexcept { return velocity_[static_cast<std::size_t>(k)]; }
    double torque(int k) const noexcept { return torque_[static_cast<std::size_t>(k)]; }

private:
    double sensed(int k, double position) noexcept;
    double sensed_torque(int k, double torque) noexcept;

    bool active_ = false;
    bool differentiate_ = false;  // velocity from the reported positions
    double position_sigma_ = 0.0, torque_sigma_ = 0.0;
    std::vector<EncoderModel> encoder_;
    std::vector<GaussianStream> position_noise_, torque_noise_;
    std::vector<double> velocity_, torque_;
};

}  // namespace vdc::drv
