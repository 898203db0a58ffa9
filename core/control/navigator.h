// Navigation modes (thesis §6.2.3, §7.4): manual and autonomous driving, Start and Stop, and the safe
// reactions — features lost (beyond about ±20° the runners leave the view) slow the robot and then stop it,
// with the reason shown, resuming when the features return; an empty battery stops it and refuses Start.
#pragma once

#include <cstdint>
#include <string>

namespace aumer::control {

enum class Mode { kManual, kAuto };
enum class AutoState { kIdle, kTracking, kSlowing, kStopped };
const char* to_string(Mode mode);
const char* to_string(AutoState state);

struct NavigatorSettings {
  double cruise_speed_mps = 0.23;
  double slow_factor = 0.5;       // speed while features are missing
  double features_grace_s = 0.6;  // no valid pose this long → slow down
  double features_stop_s = 2.0;   // … this long → stop
  double max_heading_rad = 0.35;  // ±20°: past this the runners leave the view (§7.4)
  // Stopped this long (link, camera, features or heading lost), autonomous driving ends: a robot that has
  // stood still must not drive off by itself when its input returns, when someone may have walked up to it
  // (operator tryout: it drove off when the link came back after 34 s). A shorter interruption resumes.
  double max_stopped_s = 5.0;
};

struct NavigatorInputs {
  std::uint64_t now_us = 0;
  // A pose to steer by: vision has corrected it at least once (with ekf feedback the odometry carries it
  // since; freshness is last_vision_us's business).
  bool pose_valid = false;
  std::uint64_t last_vision_us = 0;  // capture time of the last accepted frame
  double heading_rad = 0.0;
  bool battery_empty = false;
  bool link_up = true;
  // The camera reports a fault (unplugged, the recording ended): a loss of features is named as the camera's
  // (tryout: a recording that ended read "ceiling features lost").
  bool camera_down = false;
  std::uint64_t last_frame_us = 0;  // capture time of the last frame, whatever the estimator made of it
  // The camera is back from a fault, and its frames are held until its roll is judged (a median of three
  // readings): still the camera's interruption, not the features'.
  bool camera_checking = false;
  // What the estimator said of the last frame when it gave no pose (empty otherwise): a Start refused for
  // want of a pose quotes it, since the runners may be in plain view and refused.
  std::string last_frame_error;
  // The last frame's pose was gated by the filter, and this many gated frames agree with it (PoseFilter's
  // run; 0 when the last frame was taken or gave no pose). One refuses Start (it may be an outlier, and the
  // next frame clears it); two that agree slow autonomous driving at once, named as a dispute rather than as
  // features lost (review: it drove at cruise speed on the disputed pose until the grace ran out).
  int disputing_frames = 0;
};

struct NavigatorOutput {
  double speed_mps = 0.0;  // driving speed to use; steering comes from the pose tracker
  bool drive = false;      // false: command zero
  std::string reason;      // why it is not tracking, for the operator
  // Set on the step that returns to tracking after an interruption, naming what came back ("ceiling features
  // back: tracking", "motor board link back: tracking"), for the operator's event log.
  std::string resumed;
};

class Navigator {
 public:
  explicit Navigator(const NavigatorSettings& settings = {});
  // Operator requests; Start is refused (false, with reason) when the battery is empty or the link is down.
  bool start(const NavigatorInputs& in, std::string& reason);
  void stop();
  Mode mode() const { return mode_; }
  AutoState state() const { return state_; }
  NavigatorOutput step(const NavigatorInputs& in);

 private:
  NavigatorOutput drive_or_stop(const NavigatorInputs& in);
  NavigatorSettings settings_;
  std::string heading_limit_text_;  // "±20°", the configured limit, formatted once (not per control step)
  std::string at_most_text_;        // " (5 s at most)": how long a stop may last before the run ends
  Mode mode_ = Mode::kManual;
  AutoState state_ = AutoState::kIdle;
  // What interrupted tracking, so that its return can be named.
  enum class Interruption { kNone, kLink, kFeatures, kCamera, kHeading, kDisputed };
  Interruption interruption_ = Interruption::kNone;
  std::uint64_t stopped_since_us_ = 0;      // when the present stop began; 0 while driving
  std::uint64_t camera_lost_frame_us_ = 0;  // the last frame when the camera went down
};

}  // namespace aumer::control
