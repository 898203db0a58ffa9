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

void SimCamera::capture_until(std::uint64_t now_us) {
  if (!open_) return;
  if (unplugged_) {
    std::lock_guard<std::mutex> lock(mutex_);
    in_flight_.clear();
    next_capture_us_ = 0;  // capture restarts when plugged back
    return;
  }
  const auto period_us = static_cast<std::uint64_t>(std::llround(1e6 / settings_.rate_hz));
  std::uint64_t next;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (next_capture_us_ == 0) next_capture_us_ = now_us;
    next = next_capture_us_;
  }
  while (now_us >= next) {
    sim::SensorEffects effects = settings_.effects;
    // Auto-exposure wanders slowly (a few seconds' period) around its setting.
    const double t = next * 1e-6;
    effects.exposure *= 1.0 + settings_.exposure_drift * std::sin(0.9 * t + exposure_phase_);
    effects.seed = rng_();
    InFlight pending;
    const sim::CameraPoseInWorld pose = pose_at_();
    bool earlier_in_flight;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      earlier_in_flight = !in_flight_.empty();
    }
    // Handed to the launcher's thread only while an earlier frame is in flight: its estimate, when it is
    // grabbed, then runs while this one is drawn. With none (the frame before was grabbed before this
    // exposure: latency plus up to one control period shorter than the frame period, such as 20 ms at
    // 30 Hz), nothing would run meanwhile, and the hand-off alone cost 17 % (30 Hz at 20 ms: 61 → 51× real
    // time): drawn here, as without a launcher.
    if (launch_ && earlier_in_flight) {
      // Drawn there, finished (the sensor effects) on this side when due.
      pending.radiance = launch_([this, pose] {
        cv::Mat radiance;
        renderer_.draw(pose, radiance);
        return radiance;
      });
      last_launched_ = pending.radiance;
      pending.effects = effects;
    } else {
      // The renderer's buffers are this side's once the last frame handed off is drawn (one dropped by an
      // unplug may still be).
      if (last_launched_.valid()) {
        last_launched_.wait();
        last_launched_ = {};  // nor keep its radiance alive
      }
      pending.frame.gray = renderer_.render(pose, effects);  // outside the lock: grab never waits for it
    }
    pending.frame.capture_us = next;
    std::lock_guard<std::mutex> lock(mutex_);
    pending.frame.sequence = sequence_++;
    in_flight_.push_back(std::move(pending));
    next = next_capture_us_ += period_us;
  }
}

std::uint64_t SimCamera::latency_us() const {
  return static_cast<std::uint64_t>(std::llround(settings_.latency_s * 1e6));
}

void SimCamera::finish(InFlight& pending) {
  if (!pending.radiance.valid()) return;
  cv::Mat radiance = pending.radiance.get();  // waits for the drawing; its exception comes out here
  pending.radiance = {};
  pending.frame.gray = renderer_.finish(radiance, pending.effects);
}

void SimCamera::finish_arrived(std::uint64_t now_us) {
  std::lock_guard<std::mutex> lock(mutex_);
  for (InFlight& pending : in_flight_) {
    if (pending.frame.capture_us + latency_us() > now_us) break;
    finish(pending);
  }
}

std::optional<CameraFrame> SimCamera::grab(std::uint64_t now_us) {
  if (!open_ || unplugged_) return std::nullopt;
  // The newest frame that has arrived; older ones are dropped, as a camera's driver overwrites a buffer the
  // reader has not taken (a CLI audit: a camera faster than the control loop queued one frame a step, and at
  // 240 Hz against 100 Hz steps the poses were 2.8 s old and the run lost its features).
  InFlight pending;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    bool arrived = false;
    while (!in_flight_.empty() && in_flight_.front().frame.capture_us + latency_us() <= now_us) {
      if (arrived) ++dropped_;
      pending = std::move(in_flight_.front());
      in_flight_.pop_front();
      arrived = true;
    }
    if (!arrived) return std::nullopt;
  }
  finish(pending);  // done already when the plant called finish_arrived
  return std::move(pending.frame);
}

std::string SimCamera::describe() const {
  // The look is named unless it is the default one (an operator tryout on sim:lab read only "sim").
  const std::string source = settings_.look == "realistic" ? "sim" : "sim:" + settings_.look;
  char text[128];
  std::snprintf(text, sizeof text, "%s: rendered ceiling %dx%d at %.1f Hz, %.0f ms latency", source.c_str(),
                renderer_.camera().width, renderer_.camera().height, settings_.rate_hz,
                settings_.latency_s * 1e3);
  return text;
}

}  // namespace aumer::hal
