// Checkerboard camera calibration (thesis §5.7, Table 5.1) with OpenCV: corner detection to sub-pixel
// accuracy, Zhang's method with the thesis' two trials, per-view errors, and distortion maps (Figs. 5.5–5.6).
#pragma once

#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "core/vision/camera_model.h"

namespace aumer::calib {

enum class CalibrationModel {
  kTrial1,  // focal length and principal point; unit aspect ratio, zero skew, no distortion (Table 5.1 trial
            // 1)
  kTrial2,  // fx, fy, principal point, k1 k2 p1 p2 (trial 2)
  kFull,    // fx, fy, principal point, k1 k2 p1 p2 k3 (OpenCV's usual model)
};
std::optional<CalibrationModel> parse_calibration_model(const std::string& name);

struct BoardSpec {
  cv::Size inner_corners{9, 6};  // columns × rows of inner corners
  double square_m = 0.025;
};

// Inner corners of the board in an 8-bit gray image, refined to sub-pixel accuracy, or nothing.
std::optional<std::vector<cv::Point2f>> find_board_corners(const cv::Mat& gray, const BoardSpec& board);

struct CalibrationResult {
  bool ok = false;
  std::string error;
  vision::CameraIntrinsics camera;
  double rms_px = 0;                        // over all corners of all views
  std::vector<double> per_view_rms_px;      // in the order of the views given
  std::optional<double> normal_spread_deg;  // the widest angle between two views' board normals, once fitted
  std::vector<double> parameter_sigma;  // standard deviations: fx fy cx cy k1 k2 p1 p2 k3 (cf. Table 5.1 ±)
};

// Zhang's method on the views' corners. Not ok, naming the problem, with fewer than three different views or
// when the views leave the intrinsics too uncertain (a σ of the focal length over 5 % of it, or of the
// principal point over 5 % of the image size), show the board at one orientation (normals within 3°), or
// give a view over 160° wide.
CalibrationResult calibrate_camera(const std::vector<std::vector<cv::Point2f>>& views, cv::Size image_size,
                                   const BoardSpec& board, CalibrationModel model);

// Displacement, in pixels, that the radial (eq. 5.4) or tangential (eq. 5.5) part of the distortion adds at
// each pixel: the maps of Figs. 5.5 and 5.6, as CV_32F images of the camera's size.
cv::Mat radial_distortion_map_px(const vision::CameraIntrinsics& camera);
cv::Mat tangential_distortion_map_px(const vision::CameraIntrinsics& camera);

}  // namespace aumer::calib
