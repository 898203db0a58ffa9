// The firmware's host port: the simulated world (core/sim/world: drive train, battery, body) behind
// BoardPort, with a transmit queue drained at the line's baud rate. Used by `aumer-firmware` (over a pty) and
// by hal's in-process board.
#pragma once

#include <cstdint>
#include <random>
#include <string>

#include "core/sim/world.h"
#include "firmware/board.h"

namespace aumer::firmware {

class SimulatedDriveTrainPort : public BoardPort {
 public:
  explicit SimulatedDriveTrainPort(const sim::WorldSettings& world = {});

  // BoardPort
  std::int32_t encoder_counts(int wheel) override;
  void set_drive(int wheel, std::int16_t duty) override { bridge_.duty[wheel] = duty; }
  void enable_drivers(bool on) override { bridge_.enabled = on; }
  std::uint16_t battery_millivolts() override;
  // As the MCU port's 512-byte buffer: a frame is queued whole or not at all (review: unbounded, a flood of
  // requests queued replies for seconds, and the reply to <Q> came 6.1 s late).
  static constexpr std::size_t kTransmitCapacity = 511;
  void uart_write(const char* data, std::size_t length) override {
    if (tx_.size() + length > kTransmitCapacity) {
      ++frames_dropped_;
      return;
    }
    tx_.append(data, length);
  }
  std::size_t uart_pending() override { return tx_.size(); }
  std::uint32_t frames_dropped() const { return frames_dropped_; }

  // Advances the world by dt_s with the present drive outputs (substeps of at most 1 ms).
  void step_physics(double dt_s) { world_.advance(dt_s, bridge_); }
  // Takes up to `max_bytes` queued transmit bytes (the line's pace is the caller's).
  std::string take_transmit(std::size_t max_bytes);
  std::size_t transmit_pending() const { return tx_.size(); }

  sim::World& world() { return world_; }
  const sim::World& world() const { return world_; }
  model::DriveTrain& drive_train() { return world_.drive_train(); }
  model::Battery& battery() { return world_.battery(); }
  bool drivers_enabled() const { return bridge_.enabled; }
  std::int16_t duty(int wheel) const { return bridge_.duty[wheel]; }
  // Sensor noise (an odometry error source): Gaussian jitter of each encoder read, counts; 0 = exact.
  void set_encoder_noise(double stddev_counts, std::uint64_t seed);
  // The counters restart from 0 where the wheels are now, as the MCU's do at power-up.
  void zero_encoder_counts();

 private:
  sim::World world_;
  sim::BridgeOutput bridge_;
  double encoder_noise_counts_ = 0.0;
  std::int32_t counts_at_zero_[2] = {0, 0};
  std::mt19937_64 rng_{1};
  std::string tx_;
  std::uint32_t frames_dropped_ = 0;
};

}  // namespace aumer::firmware
