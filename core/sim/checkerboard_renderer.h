// Synthetic checkerboard photographs with known intrinsics, distortion and board pose: the test oracle of
// `aumer calibrate`.
#pragma once

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "core/vision/camera_model.h"

namespace aumer::sim {

struct CheckerboardView {
  Eigen::Matrix3d board_to_camera = Eigen::Matrix3d::Identity();  // rotation of board axes into the camera
  Eigen::Vector3d board_origin_in_camera_m{0, 0, 0.5};            // the first inner corner
};

// Renders a board with `inner_cols × inner_rows` inner corners and `square_m` squares (a white margin of
// half a square around the outer squares) on a mid-gray background, 3 × 3 supersampled, then blur and noise.
cv::Mat render_checkerboard(const vision::CameraIntrinsics& camera, int inner_cols, int inner_rows,
                            double square_m, const CheckerboardView& view, double blur_sigma_px = 0.7,
                            double noise_sigma = 2.0, unsigned seed = 1);

}  // namespace aumer::sim
