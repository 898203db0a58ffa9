// Host port of the firmware; see sim_port.h.
#include "firmware/host/sim_port.h"

#include <algorithm>
#include <cmath>

namespace aumer::firmware {

SimulatedDriveTrainPort::SimulatedDriveTrainPort(const sim::WorldSettings& world) : world_(world) {
  set_encoder_noise(world.errors.encoder_noise_counts, world.errors.seed * 31 + 7);
}

std::int32_t SimulatedDriveTrainPort::encoder_counts(int wheel) {
  const model::DriveTrain& drive = world_.drive_train();
  const double angle = wheel == 0 ? drive.left_angle_rad() : drive.right_angle_rad();
  const std::int32_t counts = static_cast<std::int32_t>(
      static_cast<std::uint32_t>(model::encoder_counts(angle, drive.derived().counts_per_wheel_rev)) -
      static_cast<std::uint32_t>(counts_at_zero_[wheel]));
  if (encoder_noise_counts_ <= 0) return counts;
  const auto noise = static_cast<std::int32_t>(
      std::lround(std::normal_distribution<double>(0, encoder_noise_counts_)(rng_)));
  return static_cast<std::int32_t>(static_cast<std::uint32_t>(counts) + static_cast<std::uint32_t>(noise));
}

void SimulatedDriveTrainPort::zero_encoder_counts() {
  const model::DriveTrain& drive = world_.drive_train();
  counts_at_zero_[0] = model::encoder_counts(drive.left_angle_rad(), drive.derived().counts_per_wheel_rev);
  counts_at_zero_[1] = model::encoder_counts(drive.right_angle_rad(), drive.derived().counts_per_wheel_rev);
}

void SimulatedDriveTrainPort::set_encoder_noise(double stddev_counts, std::uint64_t seed) {
  encoder_noise_counts_ = stddev_counts;
  rng_.seed(seed);
}

std::uint16_t SimulatedDriveTrainPort::battery_millivolts() {
  return static_cast<std::uint16_t>(std::clamp(std::lround(world_.battery().voltage() * 1000.0), 0L, 65535L));
}

std::string SimulatedDriveTrainPort::take_transmit(std::size_t max_bytes) {
  const std::size_t n = std::min(max_bytes, tx_.size());
  std::string out = tx_.substr(0, n);
  tx_.erase(0, n);
  return out;
}

}  // namespace aumer::firmware
