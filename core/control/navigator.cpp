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

Navigator::Navigator(const NavigatorSettings& settings) : settings_(settings) {
  char text[32];
  std::snprintf(text, sizeof text, "±%.0f°", settings_.max_heading_rad * 180 / M_PI);
  heading_limit_text_ = text;
  std::snprintf(text, sizeof text, " (%.0f s at most)", settings_.max_stopped_s);
  at_most_text_ = text;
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
  const double since_vision_s = in.last_vision_us ? (in.now_us - in.last_vision_us) * 1e-6 : 1e9;
  const bool fresh = since_vision_s < settings_.features_grace_s;
  // A robot turned past the limit has no fresh pose because it is turned, and "turn back" is what the
  // operator needs to hear (an operator tryout at 43° read only "no fresh pose"). Without a fresh pose the
  // heading is the odometry's since the last fix, and the refusal says so: it may have drifted.
  if (std::abs(in.heading_rad) >= settings_.max_heading_rad) {
    char heading[112];
    std::snprintf(heading, sizeof heading, "%s %+.1f°, beyond %s", fresh ? "heading" : "heading by odometry",
                  in.heading_rad * 180 / M_PI, heading_limit_text_.c_str());
    reason = (fresh ? std::string(heading) : "no fresh pose, " + std::string(heading)) +
             ": the runners are out of view; turn back towards the line first" + (fresh ? "" : last_frame);
    return false;
  }
  // Start on a pose the last frame contradicts is Start on a guess (a robot lifted and set down elsewhere:
  // until its frames agree the pose is the odometry's); one outlier frame clears at the next.
  if (in.disputing_frames > 0) {
    reason = "no fresh pose: the filter gates the camera's last frames" + last_frame;
    return false;
  }
  if (!fresh) {
    reason = "no fresh pose: no camera frame has given one for a while" + last_frame;
    return false;
  }
  interruption_ = Interruption::kNone;
  mode_ = Mode::kAuto;
  state_ = AutoState::kTracking;
  return true;
}

void Navigator::stop() {
  mode_ = Mode::kManual;
  state_ = AutoState::kIdle;
}

NavigatorOutput Navigator::step(const NavigatorInputs& in) {
  NavigatorOutput out = drive_or_stop(in);
  if (mode_ != Mode::kAuto || state_ != AutoState::kStopped) {
    stopped_since_us_ = 0;
    return out;
  }
  if (!stopped_since_us_) stopped_since_us_ = in.now_us ? in.now_us : 1;
  if (in.now_us >= stopped_since_us_ + std::uint64_t(settings_.max_stopped_s * 1e6)) {
    char text[64];
    std::snprintf(text, sizeof text, "; stopped %.0f s: autonomous driving ended, Start again",
                  settings_.max_stopped_s);
    out.reason += text;
    stop();
    stopped_since_us_ = 0;
  }
  return out;
}

NavigatorOutput Navigator::drive_or_stop(const NavigatorInputs& in) {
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
    interruption_ = Interruption::kLink;
    return out;
  }
  const double since_vision_s = in.last_vision_us ? (in.now_us - in.last_vision_us) * 1e-6 : 1e9;
  const bool heading_out = std::abs(in.heading_rad) >= settings_.max_heading_rad;
  const bool disputed = in.disputing_frames >= 2;
  const bool features =
      in.pose_valid && since_vision_s < settings_.features_grace_s && !heading_out && !disputed;
  if (features) {
    if (state_ != AutoState::kTracking && interruption_ != Interruption::kNone)
      out.resumed =
          (interruption_ == Interruption::kLink       ? std::string("motor board link back")
           : interruption_ == Interruption::kFeatures ? std::string("ceiling features back")
           : interruption_ == Interruption::kCamera   ? std::string("camera back")
           : interruption_ == Interruption::kDisputed ? std::string("camera and odometry agree again")
                                                      : "heading back inside " + heading_limit_text_) +
          ": tracking";
    interruption_ = Interruption::kNone;
    state_ = AutoState::kTracking;
    out.drive = true;
    out.speed_mps = settings_.cruise_speed_mps;
    return out;
  }
  // The camera's loss lasts until a frame from it arrives again, not only while it reports a fault: a camera
  // plugged back has no frame yet. Its first frame ends it; if that gives no pose, the features are lost.
  const bool camera = in.camera_down || in.camera_checking ||
                      (interruption_ == Interruption::kCamera && in.last_frame_us <= camera_lost_frame_us_);
  const bool checking = camera && !in.camera_down && in.camera_checking;
  if (camera && interruption_ != Interruption::kCamera) camera_lost_frame_us_ = in.last_frame_us;
  if (since_vision_s < settings_.features_stop_s && !heading_out) {
    state_ = AutoState::kSlowing;
    out.drive = true;
    out.speed_mps = settings_.slow_factor * settings_.cruise_speed_mps;
    out.reason = checking                  ? "camera back, checking its roll: slowing"
                 : camera                  ? "camera down: slowing"
                 : in.disputing_frames > 0 ? "the camera's frames disagree with the odometry: slowing"
                                           : "ceiling features lost: slowing";
    interruption_ = camera                    ? Interruption::kCamera
                    : in.disputing_frames > 0 ? Interruption::kDisputed
                                              : Interruption::kFeatures;
    return out;
  }
  state_ = AutoState::kStopped;
  // A fixed text (no heading value): the engine logs a reason each time it changes.
  if (heading_out) {
    out.reason = "heading beyond " + heading_limit_text_ + ": the runners are out of view; stopped";
    interruption_ = Interruption::kHeading;
  } else if (checking) {
    out.reason = "camera back, checking its roll: stopped" + at_most_text_;
    interruption_ = Interruption::kCamera;
  } else if (camera) {
    out.reason = "camera down: stopped until its frames return" + at_most_text_;
    interruption_ = Interruption::kCamera;
  } else if (in.disputing_frames > 0) {
    out.reason = "the camera's frames disagree with the odometry: stopped until they agree" + at_most_text_;
    interruption_ = Interruption::kDisputed;
  } else {
    out.reason = "ceiling features lost: stopped until they return" + at_most_text_;
    interruption_ = Interruption::kFeatures;
  }
  return out;
}

}  // namespace aumer::control
