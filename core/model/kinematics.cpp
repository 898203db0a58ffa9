// Differential-drive kinematics; see kinematics.h.
#include "core/model/kinematics.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace aumer::model {

BodyVelocity forward_kinematics(const DriveGeometry& g, const WheelSpeeds& w) {
  return {0.5 * g.wheel_radius_m * (w.right_radps + w.left_radps),                        // eq. 4.10
          0.5 * g.wheel_radius_m / g.half_wheelbase_m * (w.right_radps - w.left_radps)};  // eq. 4.4
}

WheelSpeeds inverse_kinematics(const DriveGeometry& g, const BodyVelocity& b) {
  return {(b.v_mps - g.half_wheelbase_m * b.omega_radps) / g.wheel_radius_m,
          (b.v_mps + g.half_wheelbase_m * b.omega_radps) / g.wheel_radius_m};
}

double curvature(const BodyVelocity& b) {
  if (b.v_mps == 0.0)
    return b.omega_radps == 0.0 ? 0.0 : std::copysign(std::numeric_limits<double>::infinity(), b.omega_radps);
  return b.omega_radps / b.v_mps;
}

BodyVelocity scale_to_wheel_limits(const DriveGeometry& g, const BodyVelocity& desired, double* sigma_out) {
  const WheelSpeeds w = inverse_kinematics(g, desired);
  const double sigma = std::max({1.0, std::abs(w.left_radps) / g.max_wheel_speed_radps,
                                 std::abs(w.right_radps) / g.max_wheel_speed_radps});
  if (sigma_out) *sigma_out = sigma;
  return {desired.v_mps / sigma, desired.omega_radps / sigma};
}

}  // namespace aumer::model
