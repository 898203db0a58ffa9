// The firmware's host port: the simulated drive train (core/model) behind BoardPort, with a transmit queue
// drained at the line's baud rate. Used by `aumer-firmware` (over a pty) and by hal's in-process board.
#pragma once

#include <cstdint>
#include <random>
#include <string>

#include "core/model/drive_train.h"
#include "firmware/board.h"

namespace aumer::firmware {

class SimulatedDriveTrainPort : public BoardPort {
 public:
  SimulatedDriveTrainPort(const model::DriveTrainParams& drive = {},
                          const model::BatteryParams& battery = {});

  // BoardPort
  std::int32_t encoder_counts(int wheel) override;
  void set_drive(int wheel, std::int16_t duty) override { duty_[wheel] = duty; }
  void enable_drivers(bool on) override { enabled_ = on; }
  std::uint16_t battery_millivolts() override;
  void uart_write(const char* data, std::size_t length) override { tx_.append(data, length); }

  // Advances the plant by dt_s with the present drive outputs.
  void step_physics(double dt_s);
  // Takes up to `max_bytes` queued transmit bytes (the line's pace is the caller's).
  std::string take_transmit(std::size_t max_bytes);
  std::size_t transmit_pending() const { return tx_.size(); }

  model::DriveTrain& drive_train() { return drive_; }
  model::Battery& battery() { return battery_; }
  bool drivers_enabled() const { return enabled_; }
  std::int16_t duty(int wheel) const { return duty_[wheel]; }
  // Sensor noise (an odometry error source): Gaussian jitter of each encoder read, counts; 0 = exact.
  void set_encoder_noise(double stddev_counts, std::uint64_t seed);

 private:
  model::DriveTrain drive_;
  model::Battery battery_;
  bool enabled_ = false;
  std::int16_t duty_[2] = {0, 0};
  double encoder_noise_counts_ = 0.0;
  std::mt19937_64 rng_{1};
  std::string tx_;
};

}  // namespace aumer::firmware
