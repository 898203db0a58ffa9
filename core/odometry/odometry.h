// Dead reckoning (thesis §4.5.2) and the thesis' fusion schemes (§7.3.1, Tables 7.1–7.2): odometry from
// encoder counts (eqs. 4.87–4.92) or from wheel speeds (eqs. 4.81–4.86), optionally reset by the vision
// heading, or by the vision heading and lateral position, whenever a frame's estimate arrives (or, as an
// option, at the frame's capture time: VisionTime).
#pragma once

#include "core/model/pose.h"

#include <cstdint>
#include <deque>
#include <optional>
#include <string>

namespace aumer::odometry {

using Pose2 = model::VehiclePose;

struct OdometryGeometry {
  double wheel_radius_m = 0.088;
  double half_wheelbase_m = 0.2064;
  double counts_per_wheel_rev = 33536.0;
};

// eqs. 4.87–4.92: Δu = C_m·N per wheel, ΔU = (Δu_l + Δu_r)/2, Δθ = (Δu_r − Δu_l)/(2b); the position advances
// along the updated heading (as eqs. 4.88–4.89 write it).
class EncoderOdometry {
 public:
  explicit EncoderOdometry(const OdometryGeometry& g = {}) : geometry_(g) {}
  void reset(const Pose2& pose) { pose_ = pose; }
  void update(std::int32_t left_counts, std::int32_t right_counts);
  // The next counts are a new baseline, not motion (a board that restarted counts from 0 again).
  void rebase() { last_left_.reset(), last_right_.reset(); }
  const Pose2& pose() const { return pose_; }
  Pose2& mutable_pose() { return pose_; }

 private:
  OdometryGeometry geometry_;
  Pose2 pose_;
  std::optional<std::int32_t> last_left_, last_right_;
};

// eqs. 4.81–4.86: v and ω from the wheel speeds, integrated exactly on an arc over dt (straight when ω = 0).
class VelocityOdometry {
 public:
  explicit VelocityOdometry(const OdometryGeometry& g = {}) : geometry_(g) {}
  void reset(const Pose2& pose) { pose_ = pose; }
  void update(double left_radps, double right_radps, double dt_s);
  const Pose2& pose() const { return pose_; }
  Pose2& mutable_pose() { return pose_; }

 private:
  OdometryGeometry geometry_;
  Pose2 pose_;
};

// What a scheme takes from vision (Tables 7.1–7.2 rows).
enum class VisionUse { kNone, kHeading, kHeadingAndLateral };

// When a vision pose takes effect. kArrival is the thesis as it ran: its navigation log stamped each pose
// when it was computed (listing C, CNavigation::SaveNavigationMetrics: TickCount at the save), so its
// resampled data carried the camera's latency, and a pose replaced the odometry then, stale by v·τ. kCapture
// puts it at the frame's capture time and carries the odometry since then onto it, as the team's filter
// does (review: at 0.5 s latency the lateral schemes' J was mostly that staleness, 16× their J at 1 ms).
enum class VisionTime { kArrival, kCapture };

// The pose `p` moved with the correction that takes `odometry_then` to `corrected_then`: the same rigid
// motion of the plane (a turn about the pose then, and a shift), so the odometry since then keeps its shape.
Pose2 carried_onto(const Pose2& p, const Pose2& odometry_then, const Pose2& corrected_then);

// One of the thesis' six schemes: an odometry source and what vision replaces when a frame arrives.
class FusionScheme {
 public:
  FusionScheme(std::string name, bool from_encoders, VisionUse use, const OdometryGeometry& g = {},
               VisionTime when = VisionTime::kArrival);
  const std::string& name() const { return name_; }
  VisionUse vision_use() const { return use_; }
  void reset(const Pose2& pose);
  // `stamp_us` orders the samples for kCapture (the telemetry's own stamp).
  void on_telemetry(std::int32_t left_counts, std::int32_t right_counts, double left_radps,
                    double right_radps, double dt_s, std::uint64_t stamp_us = 0);
  // `capture_us`: when the frame was taken (kCapture; kArrival ignores it). The odometry's pose then is
  // interpolated between the samples around it. A capture older than the odometry kept (10 s) takes effect
  // now, as under kArrival.
  void on_vision(double heading_rad, double lateral_m, std::uint64_t capture_us = 0);
  void rebase() { encoder_.rebase(); }  // see EncoderOdometry::rebase
  const Pose2& pose() const;

 private:
  Pose2& odometry_pose() { return from_encoders_ ? encoder_.mutable_pose() : velocity_.mutable_pose(); }

  std::string name_;
  bool from_encoders_;
  VisionUse use_;
  VisionTime when_;
  EncoderOdometry encoder_;
  VelocityOdometry velocity_;
  struct Sample {
    std::uint64_t stamp_us;
    Pose2 pose;
  };
  std::deque<Sample> history_;  // kCapture: the pose after each telemetry sample, the last 10 s
};

}  // namespace aumer::odometry
