// Draws an estimate over its camera image: runner lines, the direction to the vanishing point, the
// hypothetical points of §6.5.3 and a status line (the console's video overlay, and `aumer demo`).
#pragma once

#include <cmath>
#include <opencv2/core.hpp>

#include "core/vision/ceiling_estimator.h"

namespace aumer::app {

// `value` as a readout with `decimals` decimals shows it: 0 when it rounds to zero, so that a robot at rest
// reads +0.00, not -0.00 (printf keeps the sign of a tiny negative).
inline double readout(double value, int decimals) {
  const double unit = std::pow(10.0, -decimals);
  return std::abs(value) < 0.5 * unit ? 0.0 : value;
}

// `accepted`: whether the pose filter took the estimate; one it gated out is drawn amber as REJECTED, never
// green (the console must not show a lateral offset the map does not believe). `level_camera` is the camera
// the estimate was made with, the mount's roll included: the estimate's lines are the level camera's.
cv::Mat draw_estimate_overlay(const cv::Mat& gray, const vision::LevelCamera& level_camera,
                              const vision::PoseEstimate& estimate, bool accepted = true);

}  // namespace aumer::app
