// Host port of the firmware; see sim_port.h.
#include "firmware/host/sim_port.h"

#include <algorithm>
#include <cmath>

namespace aumer::firmware {

SimulatedDriveTrainPort::SimulatedDriveTrainPort(const model::DriveTrainParams& drive,
                                                 const model::BatteryParams& battery)
    : drive_(drive), battery_(battery) {
  battery_.step(0.0, 0.0);
}

std::int32_t SimulatedDriveTrainPort::encoder_counts(int wheel) {
  const double angle = wheel == 0 ? drive_.left_angle_rad() : drive_.right_angle_rad();
  const std::int32_t counts = model::encoder_counts(angle, drive_.derived().counts_per_wheel_rev);
  if (encoder_noise_counts_ <= 0) return counts;
  return counts + static_cast<std::int32_t>(
                      std::lround(std::normal_distribution<double>(0, encoder_noise_counts_)(rng_)));
}

void SimulatedDriveTrainPort::set_encoder_noise(double stddev_counts, std::uint64_t seed) {
  encoder_noise_counts_ = stddev_counts;
  rng_.seed(seed);
}

std::uint16_t SimulatedDriveTrainPort::battery_millivolts() {
  return static_cast<std::uint16_t>(std::clamp(std::lround(battery_.voltage() * 1000.0), 0L, 65535L));
}

void SimulatedDriveTrainPort::step_physics(double dt_s) {
  // The H-bridge applies duty/255 of the battery's terminal voltage (averaged PWM).
  const double supply = battery_.voltage();
  drive_.step(dt_s, duty_[0] / 255.0 * supply, duty_[1] / 255.0 * supply, enabled_, enabled_);
  battery_.step(dt_s, std::abs(drive_.left_current_a()) + std::abs(drive_.right_current_a()));
}

std::string SimulatedDriveTrainPort::take_transmit(std::size_t max_bytes) {
  const std::size_t n = std::min(max_bytes, tx_.size());
  std::string out = tx_.substr(0, n);
  tx_.erase(0, n);
  return out;
}

}  // namespace aumer::firmware
