// Navigation modes; see navigator.h.
#include "core/control/navigator.h"

#include <cmath>
#include <cstdio>

namespace aumer::control {

const char* to_string(Mode mode) {
  return mode == Mode::kAuto ? "auto" : "manual";
}

const char* to_string(AutoState state) {
  switch (state) {
    case AutoState::kIdle:
      return "idle";
    case AutoState::kTracking:
      return "tracking";
    case AutoState::kSlowing:
      return "slowing";
    case AutoState::kStopped:
      return "stopped";
  }
  return "?";
}

std::string Navigator::heading_beyond_limit(double heading_rad) const {
  char text[96];
  std::snprintf(text, sizeof text, "heading %+.0f° beyond ±%.0f°: the runners are out of view; ",
                heading_rad * 180 / M_PI, settings_.max_heading_rad * 180 / M_PI);
  return text;
}

bool Navigator::start(const NavigatorInputs& in, std::string& reason) {
  if (in.battery_empty) {
    reason = "battery empty: autonomous driving refused";
    return false;
  }
  if (!in.link_up) {
    reason = "motor board link down";
    return false;
  }
  // Start only what can run: a pose from a recent frame, with the runners in view (§7.4).
  const std::string last_frame =
      in.last_frame_error.empty() ? "" : " (last frame: " + in.last_frame_error + ")";
  if (!in.pose_valid) {
    reason = "no pose: no camera frame has given one yet" + last_frame;
    return false;
  }
  // Before freshness: a robot turned past the limit has no fresh pose because it is turned (the odometry
  // carries its heading), and "turn back" is what the operator needs to hear (an operator tryout at 43° read
  // only "no fresh pose").
  if (std::abs(in.heading_rad) >= settings_.max_heading_rad) {
    reason = heading_beyond_limit(in.heading_rad) + "turn back towards the line first";
    return false;
  }
  const double since_vision_s = in.last_vision_us ? (in.now_us - in.last_vision_us) * 1e-6 : 1e9;
  if (since_vision_s >= settings_.features_grace_s) {
    reason = "no fresh pose: no camera frame has given one for a while" + last_frame;
    return false;
  }
  mode_ = Mode::kAuto;
  state_ = AutoState::kTracking;
  return true;
}

void Navigator::stop() {
  mode_ = Mode::kManual;
  state_ = AutoState::kIdle;
}

NavigatorOutput Navigator::step(const NavigatorInputs& in) {
  NavigatorOutput out;
  if (mode_ != Mode::kAuto) return out;
  if (in.battery_empty) {
    state_ = AutoState::kStopped;
    out.reason = "battery empty";
    stop();
    return out;
  }
  if (!in.link_up) {
    state_ = AutoState::kStopped;
    out.reason = "motor board link down";
    return out;
  }
  const double since_vision_s = in.last_vision_us ? (in.now_us - in.last_vision_us) * 1e-6 : 1e9;
  const bool features = in.pose_valid && since_vision_s < settings_.features_grace_s &&
                        std::abs(in.heading_rad) < settings_.max_heading_rad;
  if (features) {
    state_ = AutoState::kTracking;
    out.drive = true;
    out.speed_mps = settings_.cruise_speed_mps;
    return out;
  }
  if (since_vision_s < settings_.features_stop_s && std::abs(in.heading_rad) < settings_.max_heading_rad) {
    state_ = AutoState::kSlowing;
    out.drive = true;
    out.speed_mps = settings_.slow_factor * settings_.cruise_speed_mps;
    out.reason = "ceiling features lost: slowing";
    return out;
  }
  state_ = AutoState::kStopped;
  out.reason = std::abs(in.heading_rad) >= settings_.max_heading_rad
                   ? heading_beyond_limit(in.heading_rad) + "stopped"
                   : "ceiling features lost: stopped until they return";
  return out;
}

}  // namespace aumer::control
