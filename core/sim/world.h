// The simulated AUMER's world, assembled once: the drive train of §4.3 behind the H-bridge, the battery, the
// body on the floor with the odometry error sources of §7.3.1, the true pose, and the camera pose through the
// mount. The firmware's host port, the in-process board, the pty firmware, the simulated camera, `aumer sim`
// and the tests all step this one object. No OpenCV: the firmware's host build links it.
#pragma once

#include <cstdint>

#include "core/model/drive_train.h"
#include "core/vision/camera_model.h"

namespace aumer::sim {

struct WorldSettings {
  model::DriveTrainParams drive;
  model::BatteryParams battery;
  model::OdometryErrors errors;  // true geometry vs nominal; the encoder noise is read by the port
  vision::VehiclePose start;
  vision::CameraMount mount;
};

// What the motor board drives: duty in PWM counts of ±255 (the fraction of the battery's terminal voltage the
// H-bridge applies), and the driver enables.
struct BridgeOutput {
  std::int16_t duty[2] = {0, 0};
  bool enabled = false;
};

class World {
 public:
  // Physics never takes a larger step than this, whatever the gap since the last call (Gazebo, MuJoCo): the
  // motor's electrical time constant is ~0.1 s, and explicit steps of a large gap blow up (13 rad/s from a
  // 1.2 s step with 0.94 rad/s commanded).
  static constexpr double kMaxSubstepS = 1e-3;
  // A call spanning more than this is a stall of whoever drives the world: counted and reported.
  static constexpr double kStallS = 0.05;

  explicit World(const WorldSettings& settings = {});

  // Advances by dt_s with the bridge's present output, in substeps of at most kMaxSubstepS.
  void advance(double dt_s, const BridgeOutput& bridge);

  model::DriveTrain& drive_train() { return drive_; }
  const model::DriveTrain& drive_train() const { return drive_; }
  model::Battery& battery() { return battery_; }
  const model::Battery& battery() const { return battery_; }
  const WorldSettings& settings() const { return settings_; }

  vision::VehiclePose true_pose() const { return {body_.x_m(), body_.y_m(), body_.heading_rad()}; }
  double travelled_m() const { return body_.distance_m(); }
  vision::CameraPoseInWorld camera_pose() const {
    return vision::camera_in_world(true_pose(), settings_.mount);
  }
  void set_pose(const vision::VehiclePose& pose) { body_.set_pose(pose.x_m, pose.y_m, pose.heading_rad); }
  // The camera's bracket knocked on the way (tests): the camera sees the world through this mount from now.
  void set_mount(const vision::CameraMount& mount) { settings_.mount = mount; }

  double simulated_s() const { return simulated_s_; }
  // A driver that steps the world in pieces (the pty firmware interleaves the board's service) reports the
  // whole gap it is catching up on here.
  void record_gap(double gap_s);
  // Stalls: gaps of more than kStallS (integrated in substeps all the same), and the longest gap.
  std::uint64_t stalls() const { return stalls_; }
  double longest_gap_s() const { return longest_gap_s_; }

 private:
  void substep(double dt_s, const BridgeOutput& bridge);
  WorldSettings settings_;
  model::DriveTrain drive_;
  model::Battery battery_;
  model::VehicleBody body_;
  double simulated_s_ = 0.0;
  std::uint64_t stalls_ = 0;
  double longest_gap_s_ = 0.0;
};

}  // namespace aumer::sim
