// Pinhole camera with OpenCV's radial-tangential distortion (thesis §5.2–5.3, §5.6) and the ceiling geometry
// shared by the estimator and the renderer (§6.4–6.5). Frames and signs follow CONVENTIONS.md.
#pragma once

#include "core/model/pose.h"

#include <Eigen/Core>
#include <array>
#include <cmath>

namespace aumer::vision {

// Intrinsics in pixels; pixel (0, 0) is the centre of the top-left pixel.
struct CameraIntrinsics {
  int width = 320;
  int height = 240;
  double fx = 400.35;  // Table 5.1 trial 1, halved for 320 × 240 (§7.2)
  double fy = 400.35;
  double cx = 181.35;
  double cy = 119.05;
  std::array<double, 5> distortion{0, 0, 0, 0, 0};  // OpenCV order k1 k2 p1 p2 k3 (eqs. 5.3–5.5)

  // Defined here, inline: the estimator calls these for every pixel it walks along a line.
  bool has_distortion() const {
    for (double k : distortion)
      if (k != 0.0) return true;
    return false;
  }
  // Normalised undistorted image coordinates (x/z, y/z) → distorted normalised coordinates.
  Eigen::Vector2d distort(const Eigen::Vector2d& undistorted) const {
    const auto [k1, k2, p1, p2, k3] = distortion;
    const double x = undistorted.x(), y = undistorted.y();
    const double r2 = x * x + y * y;
    const double radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3));   // eq. 5.3
    const double dx = 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x);  // eq. 5.5 (tangential)
    const double dy = p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y;
    return {x * radial + dx, y * radial + dy};
  }
  // Distorted pixel → normalised undistorted coordinates (Newton iterations on the lens model).
  Eigen::Vector2d pixel_to_normalized(const Eigen::Vector2d& pixel) const;
  // Normalised undistorted coordinates → distorted pixel.
  Eigen::Vector2d normalized_to_pixel(const Eigen::Vector2d& normalized) const {
    const Eigen::Vector2d d = has_distortion() ? distort(normalized) : normalized;
    return {cx + fx * d.x(), cy + fy * d.y()};
  }
  // Ideal pinhole projection without distortion (for points such as a vanishing point far outside the image).
  Eigen::Vector2d normalized_to_ideal_pixel(const Eigen::Vector2d& normalized) const {
    return {cx + fx * normalized.x(), cy + fy * normalized.y()};
  }
  // Intrinsics for an image resized by `scale` (e.g. 0.5 for 640×480 → 320×240), exact under the
  // pixel-centre convention: u' + 0.5 = scale·(u + 0.5).
  CameraIntrinsics scaled(double scale) const;
};

// How the camera sits on the vehicle (CONVENTIONS.md "Camera mount").
struct CameraMount {
  Eigen::Vector3d position_m{0.0, 0.0, 0.36};    // in the vehicle frame: x right, y forward, z up
  double pan_rad = 0.0;                          // counter-clockwise about z_r
  double elevation_rad = 27.9 * (M_PI / 180.0);  // optical axis above the horizontal (§7.4)
  // About the optical axis, positive turning the image's x axis (right) towards its y axis (down): the camera
  // turns clockwise seen from behind it, and the scene turns counter-clockwise in the image. The thesis takes
  // the roll φ of eq. 6.7 as zero (§6.4.2); each degree unaccounted for costs the default estimator 0.47° of
  // heading and 32 mm of lateral position (README, "Camera roll").
  double roll_rad = 0.0;
};

using model::VehiclePose;

// Where the camera is in the world: position of its centre on the floor plane, azimuth (yaw, CCW from Y_w)
// and elevation of the optical axis, and its roll about that axis (CameraMount::roll_rad). Height does not
// matter: the ceiling is given relative to it.
struct CameraPoseInWorld {
  double x_m = 0.0;
  double y_m = 0.0;
  double yaw_rad = 0.0;
  double elevation_rad = 27.9 * (M_PI / 180.0);
  double roll_rad = 0.0;
};

// The one vehicle ↔ camera transform (eqs. 6.51–6.54): t_c = t_r + R_z(θ)·t_c^r, yaw_c = θ + pan.
CameraPoseInWorld camera_in_world(const VehiclePose& vehicle, const CameraMount& mount);
// Its inverse for what the ceiling reveals: the vehicle's heading and lateral position from the camera's
// yaw and lateral position (the camera's y along the runners is not observable, nor needed).
struct VehicleLateral {
  double heading_rad = 0.0;
  double lateral_m = 0.0;
};
VehicleLateral vehicle_from_camera(double camera_yaw_rad, double camera_x_m, const CameraMount& mount);

// Rotation whose columns are the OpenCV camera axes (x right, y down, z optical) in the world frame, for a
// camera whose optical axis has azimuth `camera_yaw_rad` (CCW from Y_w) and elevation `elevation_rad`, turned
// by `roll_rad` about that axis (CameraMount::roll_rad). This is the thesis' R_c^w of eq. 6.7 with
// ψ = 90° − elevation, θ = yaw, converted from its camera frame (K' of eq. 6.14) to OpenCV's.
Eigen::Matrix3d camera_rotation_in_world(double camera_yaw_rad, double elevation_rad, double roll_rad = 0.0);

// The camera as a level one sees it: pixels ↔ normalised undistorted coordinates of the camera turned back
// about its optical axis by the mount's roll. The estimator's geometry (eqs. 6.20–6.25, §6.5.3) is that of a
// camera with zero roll; it works in this frame, and with zero roll the two are the same. A rotation about
// the optical axis keeps z, so it is a plane rotation of the normalised coordinates.
class LevelCamera {
 public:
  LevelCamera(const CameraIntrinsics& lens, double roll_rad)
      : lens_(lens), roll_rad_(roll_rad), cos_(std::cos(roll_rad)), sin_(std::sin(roll_rad)) {}
  const CameraIntrinsics& lens() const { return lens_; }
  double roll_rad() const { return roll_rad_; }

  Eigen::Vector2d pixel_to_normalized(const Eigen::Vector2d& pixel) const {
    return level(lens_.pixel_to_normalized(pixel));
  }
  Eigen::Vector2d normalized_to_pixel(const Eigen::Vector2d& normalized) const {
    return lens_.normalized_to_pixel(camera(normalized));
  }
  Eigen::Vector2d normalized_to_ideal_pixel(const Eigen::Vector2d& normalized) const {
    return lens_.normalized_to_ideal_pixel(camera(normalized));
  }
  // The camera's normalised coordinates → the level camera's (p_level = R_z(roll)·p_camera), and back.
  Eigen::Vector2d level(const Eigen::Vector2d& p) const {
    return {cos_ * p.x() - sin_ * p.y(), sin_ * p.x() + cos_ * p.y()};
  }
  Eigen::Vector2d camera(const Eigen::Vector2d& p) const {
    return {cos_ * p.x() + sin_ * p.y(), -sin_ * p.x() + cos_ * p.y()};
  }
  // A line l·(x, y, 1) = 0 in the camera's normalised coordinates → the same line in the level camera's.
  Eigen::Vector3d level_line(const Eigen::Vector3d& l) const {
    const Eigen::Vector2d ab = level(l.head<2>());
    return {ab.x(), ab.y(), l.z()};
  }

 private:
  CameraIntrinsics lens_;
  double roll_rad_, cos_, sin_;
};

// Direction of the world Y axis (the runners) in normalised image coordinates, i.e. the dominant vanishing
// point: x = tan(yaw)/cos(elevation), y = tan(elevation) (eqs. 6.20–6.21 in OpenCV's frame).
Eigen::Vector2d runner_vanishing_point(double camera_yaw_rad, double elevation_rad);

// Inverse of runner_vanishing_point (eqs. 6.24–6.25): yaw and elevation from the vanishing direction
// (any scale, camera frame). Returns false when the direction points away from the ceiling's horizon.
struct CameraAngles {
  double yaw_rad = 0.0;
  double elevation_rad = 0.0;
};
CameraAngles camera_angles_from_vanishing_direction(const Eigen::Vector3d& direction_in_camera);

}  // namespace aumer::vision
