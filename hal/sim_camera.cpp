// The simulated camera; see camera.h.
#include <cmath>

#include "hal/camera.h"

namespace aumer::hal {

SimCamera::SimCamera(const vision::CameraIntrinsics& intrinsics, const sim::CeilingScene& scene,
                     const SimCameraSettings& settings, PoseSource pose_at, std::uint64_t seed)
    : renderer_(intrinsics, scene), settings_(settings), pose_at_(std::move(pose_at)), rng_(seed) {
  exposure_phase_ = std::uniform_real_distribution<double>(0, 2 * M_PI)(rng_);
}

bool SimCamera::open(std::string& error) {
  if (!(settings_.rate_hz > 0) || settings_.rate_hz > 1000) {
    error = "simulated camera rate must be in (0, 1000] Hz";
    return false;
  }
  open_ = true;
  return true;
}

std::optional<CameraFrame> SimCamera::grab(std::uint64_t now_us) {
  if (!open_) return std::nullopt;
  if (unplugged_) {
    in_flight_.clear();
    next_capture_us_ = 0;  // capture restarts when plugged back
    return std::nullopt;
  }
  const auto period_us = static_cast<std::uint64_t>(std::llround(1e6 / settings_.rate_hz));
  if (next_capture_us_ == 0) next_capture_us_ = now_us;
  while (now_us >= next_capture_us_) {
    sim::SensorEffects effects = settings_.effects;
    // Auto-exposure wanders slowly (a few seconds' period) around its setting.
    const double t = next_capture_us_ * 1e-6;
    effects.exposure *= 1.0 + settings_.exposure_drift * std::sin(0.9 * t + exposure_phase_);
    effects.seed = rng_();
    CameraFrame frame;
    frame.gray = renderer_.render(pose_at_(next_capture_us_), effects);
    frame.capture_us = next_capture_us_;
    frame.sequence = sequence_++;
    in_flight_.push_back(std::move(frame));
    next_capture_us_ += period_us;
  }
  const auto latency_us = static_cast<std::uint64_t>(std::llround(settings_.latency_s * 1e6));
  if (in_flight_.empty() || in_flight_.front().capture_us + latency_us > now_us) return std::nullopt;
  CameraFrame frame = std::move(in_flight_.front());
  in_flight_.pop_front();
  return frame;
}

sim::CameraPoseInWorld camera_pose_for_vehicle(double x_m, double y_m, double heading_rad,
                                               const vision::CameraMount& mount) {
  sim::CameraPoseInWorld pose;
  pose.x_m =
      x_m + std::cos(heading_rad) * mount.position_m.x() - std::sin(heading_rad) * mount.position_m.y();
  pose.y_m =
      y_m + std::sin(heading_rad) * mount.position_m.x() + std::cos(heading_rad) * mount.position_m.y();
  pose.yaw_rad = heading_rad + mount.pan_rad;
  pose.elevation_rad = mount.elevation_rad;
  return pose;
}

std::string SimCamera::describe() const {
  char text[96];
  std::snprintf(text, sizeof text, "sim: rendered ceiling %dx%d at %.1f Hz, %.0f ms latency",
                renderer_.camera().width, renderer_.camera().height, settings_.rate_hz,
                settings_.latency_s * 1e3);
  return text;
}

}  // namespace aumer::hal
