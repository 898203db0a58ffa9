// Thesis §5.4 optics; see optics.h.
#include "core/calib/optics.h"

#include <cmath>
#include <limits>

namespace aumer::calib {

OpticsReport compute_optics(const LensImager& lens) {
  OpticsReport r{};
  const double f = lens.focal_length_m, N = lens.f_number, pitch = lens.pixel_pitch_m;
  const double c = lens.circle_of_confusion_m > 0 ? lens.circle_of_confusion_m : pitch;
  auto field_of_view = [f](double d) { return 2.0 * std::atan(d / (2.0 * f)); };  // eq. 5.6
  r.fov_horizontal_rad = field_of_view(lens.width_px * pitch);
  r.fov_vertical_rad = field_of_view(lens.height_px * pitch);
  r.fov_diagonal_rad = field_of_view(std::hypot(lens.width_px, lens.height_px) * pitch);
  r.angular_resolution_rad = field_of_view(pitch);          // eq. 5.7
  const double aperture = f / N;                            // eq. 5.3
  r.hyperfocal_m = f * f / (c * N) * (1.0 + c / aperture);  // eq. 5.10 (= f²/(cN) + f)
  const double S = lens.subject_distance_m > 0 ? lens.subject_distance_m : r.hyperfocal_m;
  r.subject_distance_m = S;
  r.depth_of_field_near_m = S * f * f / (f * f + c * N * (S - f));  // eq. 5.8
  const double far_denominator = f * f - c * N * (S - f);           // eq. 5.9
  // At the hyperfocal distance the denominator vanishes analytically; rounding leaves ~1e-21.
  r.depth_of_field_far_m =
      far_denominator <= 1e-9 * f * f ? std::numeric_limits<double>::infinity() : S * f * f / far_denominator;
  r.depth_of_focus_near_m = S * f * f / ((c * N + f) * (S - f));  // eq. 5.11
  // eq. 5.12; with the blur circle's cone c·N at least the focal length the far limit is unbounded (the
  // formula turns negative: a CLI audit, f 0.1 mm at f/128 with 100 µm pixels).
  r.depth_of_focus_far_m =
      f > c * N ? S * f * f / ((f - c * N) * (S - f)) : std::numeric_limits<double>::infinity();
  r.focal_plane_distance_m = S * f / (S - f);  // eq. 5.13
  r.focal_plane_distance_px = r.focal_plane_distance_m / pitch;
  return r;
}

}  // namespace aumer::calib
