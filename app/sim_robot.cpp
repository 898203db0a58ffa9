// See sim_robot.h.
#include "app/sim_robot.h"

namespace aumer::app {

model::OdometryErrors SimRobot::default_errors() {
  model::OdometryErrors errors;
  errors.left_radius_scale = 1.0 - 0.001;
  errors.right_radius_scale = 1.0 + 0.001;
  errors.wheelbase_scale = 1.005;
  errors.slip_fraction_stddev = 0.003;
  return errors;
}

SimRobot::SimRobot(const model::OdometryErrors& errors, TruePose start)
    : body_(model::DriveTrainParams{}, errors) {
  body_.set_pose(start.x_m, start.y_m, start.heading_rad);
}

SimRobot::~SimRobot() {
  stop();
}

bool SimRobot::start(std::string& error) {
  if (!firmware_.open("", error)) return false;
  stop_ = false;
  thread_ = std::thread([this] {
    firmware_.run([this] { return stop_.load(); },
                  [this](std::uint64_t) {
                    auto& drive = firmware_.port().drive_train();
                    std::lock_guard<std::mutex> lock(pose_mutex_);
                    body_.step(drive.left_angle_rad() - previous_left_,
                               drive.right_angle_rad() - previous_right_);
                    previous_left_ = drive.left_angle_rad();
                    previous_right_ = drive.right_angle_rad();
                  });
  });
  return true;
}

void SimRobot::stop() {
  stop_ = true;
  if (thread_.joinable()) thread_.join();
}

TruePose SimRobot::pose() const {
  std::lock_guard<std::mutex> lock(pose_mutex_);
  return {body_.x_m(), body_.y_m(), body_.heading_rad()};
}

std::unique_ptr<hal::Camera> SimRobot::make_camera(const vision::CameraIntrinsics& intrinsics,
                                                   const vision::CameraMount& mount,
                                                   const sim::CeilingScene& scene,
                                                   const hal::SimCameraSettings& settings) {
  return std::make_unique<hal::SimCamera>(intrinsics, scene, settings, [this, mount](std::uint64_t) {
    const TruePose p = pose();
    return hal::camera_pose_for_vehicle(p.x_m, p.y_m, p.heading_rad, mount);
  });
}

}  // namespace aumer::app
