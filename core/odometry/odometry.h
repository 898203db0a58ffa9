// Dead reckoning (thesis §4.5.2) and the thesis' fusion schemes (§7.3.1, Tables 7.1–7.2): odometry from
// encoder counts (eqs. 4.87–4.92) or from wheel speeds (eqs. 4.81–4.86), optionally reset by the vision
// heading, or by the vision heading and lateral position, whenever a frame's estimate arrives.
#pragma once

#include "core/model/pose.h"

#include <cstdint>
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

// One of the thesis' six schemes: an odometry source and what vision replaces when a frame arrives.
class FusionScheme {
 public:
  FusionScheme(std::string name, bool from_encoders, VisionUse use, const OdometryGeometry& g = {});
  const std::string& name() const { return name_; }
  void reset(const Pose2& pose);
  void on_telemetry(std::int32_t left_counts, std::int32_t right_counts, double left_radps,
                    double right_radps, double dt_s);
  void on_vision(double heading_rad, double lateral_m);
  void rebase() { encoder_.rebase(); }  // see EncoderOdometry::rebase
  const Pose2& pose() const;

 private:
  std::string name_;
  bool from_encoders_;
  VisionUse use_;
  EncoderOdometry encoder_;
  VelocityOdometry velocity_;
};

}  // namespace aumer::odometry
