// Lens and imager formulas of thesis §5.4 (eqs. 5.6–5.13): field of view, angular resolution, depth of field,
// hyperfocal distance, depth of focus and focal plane distance. Lengths in metres, angles in radians.
#pragma once

namespace aumer::calib {

struct LensImager {
  double focal_length_m = 4.5e-3;  // §5.5.1: 4.5 mm lens
  double f_number = 2.2;           // N = f / D (eq. 5.3)
  double pixel_pitch_m = 5.6e-6;   // Sony ICX098AK, square pixels
  int width_px = 640;
  int height_px = 480;
  double circle_of_confusion_m = 0.0;  // 0: one pixel, the smallest a digital imager resolves (§5.4.3)
  double subject_distance_m = 0.0;     // 0: focused at the hyperfocal distance, as in §5.7.1
};

struct OpticsReport {
  double fov_horizontal_rad, fov_vertical_rad, fov_diagonal_rad;  // eq. 5.6
  double angular_resolution_rad;                                  // eq. 5.7, one pixel on the axis
  double hyperfocal_m;                                            // eq. 5.10
  double subject_distance_m;
  double depth_of_field_near_m;    // eq. 5.8
  double depth_of_field_far_m;     // eq. 5.9; +∞ at or beyond the hyperfocal distance
  double depth_of_focus_near_m;    // eq. 5.11, behind the lens
  double depth_of_focus_far_m;     // eq. 5.12
  double focal_plane_distance_m;   // eq. 5.13
  double focal_plane_distance_px;  // the same in pixels: what a calibration measures as the focal distance
};

OpticsReport compute_optics(const LensImager& lens);

}  // namespace aumer::calib
