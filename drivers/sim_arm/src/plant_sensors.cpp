#include "vdcbus/drivers/plant_sensors.hpp"

namespace vdc::drv {

PlantSensors::PlantSensors(const PlantEffects& p, int joints, double period_s)
    : active_(p.sensor_effects()), differentiate_(p.encoder() || p.position_noise > 0.0),
      position_sigma_(p.position_noise), torque_sigma_(p.torque_noise) {
    const auto n = static_cast<std::size_t>(joints);
    encoder_.assign(n, EncoderModel(p.encoder_step(), period_s));
    velocity_.assign(n, 0.0);
    torque_.assign(n, 0.0);
    for (int k = 0; k < joints; ++k) {
        position_noise_.emplace_back(p.seed, NoiseStream::position, k);
        torque_noise_.emplace_back(p.seed, NoiseStream::torque, k);
    }
}

// A stream is drawn only while its effect is on, so its sequence is the same whatever the
// other effects do.
double PlantSensors::sensed(int k, double position) noexcept {
    return position_sigma_ > 0.0 ? position + position_sigma_ * position_noise_[static_cast<std::size_t>(k)].next()
                                 : position;
}

double PlantSensors::sensed_torque(int k, double torque) noexcept {
    return torque_sigma_ > 0.0 ? torque + torque_sigma_ * torque_noise_[static_cast<std::size_t>(k)].next() : torque;
}

void PlantSensors::start(int k, double position, double velocity, double torque) noexcept {
    const auto ku = static_cast<std::size_t>(k);
    encoder_[ku].reset(sensed(k, position));
    velocity_[ku] = differentiate_ ? encoder_[ku].velocity() : velocity;
    torque_[ku] = sensed_torque(k, torque);
}

void PlantSensors::sample(int k, double position, double velocity, double torque) noexcept {
    const auto ku = static_cast<std::size_t>(k);
    encoder_[ku].sample(sensed(k, position));
    velocity_[ku] = differentiate_ ? encoder_[ku].velocity() : velocity;
    torque_[ku] = sensed_torque(k, torque);
}

}  // namespace vdc::drv
