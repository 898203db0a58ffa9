// Camera model and ceiling geometry; see camera_model.h.
#include "core/vision/camera_model.h"

#include <Eigen/Geometry>
#include <cmath>

namespace aumer::vision {

Eigen::Vector2d CameraIntrinsics::pixel_to_normalized(const Eigen::Vector2d& pixel) const {
  const Eigen::Vector2d distorted((pixel.x() - cx) / fx, (pixel.y() - cy) / fy);
  if (!has_distortion()) return distorted;
  // Newton iterations on distort(p) = distorted with the analytic Jacobian of eqs. 5.4–5.5: exact to 1e-12
  // in a few steps for any lens a calibration accepts, unlike cv::undistortPoints' fixed 5 iterations.
  const auto [k1, k2, p1, p2, k3] = distortion;
  Eigen::Vector2d p = distorted;
  for (int iteration = 0; iteration < 20; ++iteration) {
    const Eigen::Vector2d residual = distort(p) - distorted;
    if (residual.squaredNorm() < 1e-26) break;
    const double x = p.x(), y = p.y(), r2 = x * x + y * y;
    const double radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3));
    const double radial_slope = k1 + r2 * (2.0 * k2 + 3.0 * k3 * r2);  // dR/d(r²)
    const double cross = 2.0 * x * y * radial_slope + 2.0 * p1 * x + 2.0 * p2 * y;
    Eigen::Matrix2d jacobian;
    jacobian << radial + 2.0 * x * x * radial_slope + 2.0 * p1 * y + 6.0 * p2 * x, cross,  //
        cross, radial + 2.0 * y * y * radial_slope + 6.0 * p1 * y + 2.0 * p2 * x;
    p -= jacobian.partialPivLu().solve(residual);
  }
  return p;
}

CameraIntrinsics CameraIntrinsics::scaled(double scale) const {
  CameraIntrinsics out = *this;
  out.width = static_cast<int>(std::lround(width * scale));
  out.height = static_cast<int>(std::lround(height * scale));
  out.fx = fx * scale;
  out.fy = fy * scale;
  out.cx = (cx + 0.5) * scale - 0.5;
  out.cy = (cy + 0.5) * scale - 0.5;
  return out;
}

Eigen::Matrix3d camera_rotation_in_world(double camera_yaw_rad, double elevation_rad, double roll_rad) {
  // Level camera looking along Y_w: x_c = X_w, y_c = −Z_w, z_c = Y_w. Then tilt up about x (elevation) and
  // turn about Z_w (yaw), the fixed-axes composition of eq. 6.7.
  Eigen::Matrix3d level_forward;
  level_forward << 1, 0, 0,  //
      0, 0, 1,               //
      0, -1, 0;
  const Eigen::Matrix3d tilt = Eigen::AngleAxisd(elevation_rad, Eigen::Vector3d::UnitX()).toRotationMatrix();
  const Eigen::Matrix3d turn = Eigen::AngleAxisd(camera_yaw_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  // Roll last, about the camera's own optical axis: x_c turns towards y_c.
  const Eigen::Matrix3d roll = Eigen::AngleAxisd(roll_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  return turn * tilt * level_forward * roll;
}

Eigen::Vector2d runner_vanishing_point(double camera_yaw_rad, double elevation_rad) {
  return {std::tan(camera_yaw_rad) / std::cos(elevation_rad), std::tan(elevation_rad)};
}

CameraAngles camera_angles_from_vanishing_direction(const Eigen::Vector3d& d_in) {
  // Direction of Y_w in the camera frame is (sin θ, cos θ sin e, cos θ cos e); choose the sign that points
  // forward (cos θ > 0), since a vanishing point fixes a direction only up to sign.
  Eigen::Vector3d d = d_in.normalized();
  if (d.z() < 0) d = -d;
  const double cos_yaw = std::hypot(d.y(), d.z());
  return {std::atan2(d.x(), cos_yaw), std::atan2(d.y(), d.z())};
}

}  // namespace aumer::vision

namespace aumer::vision {

CameraPoseInWorld camera_in_world(const VehiclePose& vehicle, const CameraMount& mount) {
  const double c = std::cos(vehicle.heading_rad), s = std::sin(vehicle.heading_rad);
  // x_r (right) is (cos θ, sin θ) in F_w and y_r (forward) is (−sin θ, cos θ).
  const Eigen::Vector3d& p = mount.position_m;
  CameraPoseInWorld pose;
  pose.x_m = vehicle.x_m + c * p.x() - s * p.y();
  pose.y_m = vehicle.y_m + s * p.x() + c * p.y();
  pose.yaw_rad = std::remainder(vehicle.heading_rad + mount.pan_rad, 2 * M_PI);
  pose.elevation_rad = mount.elevation_rad;
  pose.roll_rad = mount.roll_rad;
  return pose;
}

VehicleLateral vehicle_from_camera(double camera_yaw_rad, double camera_x_m, const CameraMount& mount) {
  VehicleLateral v;
  v.heading_rad = std::remainder(camera_yaw_rad - mount.pan_rad, 2 * M_PI);
  const double c = std::cos(v.heading_rad), s = std::sin(v.heading_rad);
  v.lateral_m = camera_x_m - (c * mount.position_m.x() - s * mount.position_m.y());
  return v;
}

}  // namespace aumer::vision
