// Checkerboard calibration; see calibration.h.
#include "core/calib/calibration.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

namespace aumer::calib {

std::optional<CalibrationModel> parse_calibration_model(const std::string& name) {
  if (name == "trial1") return CalibrationModel::kTrial1;
  if (name == "trial2") return CalibrationModel::kTrial2;
  if (name == "full") return CalibrationModel::kFull;
  return std::nullopt;
}

std::optional<std::vector<cv::Point2f>> find_board_corners(const cv::Mat& gray, const BoardSpec& board) {
  std::vector<cv::Point2f> corners;
  const int flags = cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE | cv::CALIB_CB_FAST_CHECK;
  if (!cv::findChessboardCorners(gray, board.inner_corners, corners, flags)) return std::nullopt;
  // The Harris-style sub-pixel refinement the Calibration Toolbox applies (§5.7): an 11 × 11 window.
  cv::cornerSubPix(gray, corners, cv::Size(11, 11), cv::Size(-1, -1),
                   cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 50, 1e-4));
  return corners;
}

CalibrationResult calibrate_camera(const std::vector<std::vector<cv::Point2f>>& views, cv::Size image_size,
                                   const BoardSpec& board, CalibrationModel model) {
  CalibrationResult result;
  if (views.size() < 3) {
    result.error = "need at least 3 images with the board found, have " + std::to_string(views.size());
    return result;
  }
  // The same view twice adds no information but looks like more: three copies of one image gave fx 811 and
  // fy 769, "ok", where three different views give 538 (CLI review). A view whose corners all lie within
  // half a pixel of an earlier one's is that view again.
  std::size_t distinct = 0;
  for (std::size_t i = 0; i < views.size(); ++i) {
    bool repeat = false;
    for (std::size_t k = 0; k < i && !repeat; ++k) {
      double worst_px = 0;
      for (std::size_t c = 0; c < views[i].size() && c < views[k].size(); ++c)
        worst_px = std::max(worst_px, double(cv::norm(views[i][c] - views[k][c])));
      repeat = views[i].size() == views[k].size() && worst_px < 0.5;
    }
    distinct += !repeat;
  }
  if (distinct < 3) {
    result.error = "need at least 3 different views of the board, have " + std::to_string(distinct) + " (" +
                   std::to_string(views.size() - distinct) + " repeat an earlier image's view)";
    return result;
  }
  std::vector<cv::Point3f> board_points;
  for (int row = 0; row < board.inner_corners.height; ++row)
    for (int col = 0; col < board.inner_corners.width; ++col)
      board_points.emplace_back(float(col * board.square_m), float(row * board.square_m), 0.0f);
  const std::vector<std::vector<cv::Point3f>> object_points(views.size(), board_points);

  int flags = 0;
  switch (model) {
    case CalibrationModel::kTrial1:
      flags = cv::CALIB_FIX_ASPECT_RATIO | cv::CALIB_ZERO_TANGENT_DIST | cv::CALIB_FIX_K1 | cv::CALIB_FIX_K2 |
              cv::CALIB_FIX_K3;
      break;
    case CalibrationModel::kTrial2:
      flags = cv::CALIB_FIX_K3;
      break;
    case CalibrationModel::kFull:
      break;
  }
  cv::Mat K = cv::Mat::eye(3, 3, CV_64F);  // with FIX_ASPECT_RATIO the ratio fx/fy = 1 is taken from here
  cv::Mat distortion = cv::Mat::zeros(5, 1, CV_64F);
  std::vector<cv::Mat> rotations, translations;
  cv::Mat std_intrinsics, std_extrinsics, per_view;
  try {
    result.rms_px = cv::calibrateCamera(object_points, views, image_size, K, distortion, rotations,
                                        translations, std_intrinsics, std_extrinsics, per_view, flags);
  } catch (const cv::Exception& e) {
    result.error = std::string("calibration failed: ") + e.err;
    return result;
  }
  if (!std::isfinite(result.rms_px)) {
    result.error = "calibration did not converge";
    return result;
  }
  result.camera.width = image_size.width;
  result.camera.height = image_size.height;
  result.camera.fx = K.at<double>(0, 0);
  result.camera.fy = K.at<double>(1, 1);
  result.camera.cx = K.at<double>(0, 2);
  result.camera.cy = K.at<double>(1, 2);
  for (int i = 0; i < 5; ++i)
    result.camera.distortion[i] = distortion.at<double>(i);
  for (int i = 0; i < per_view.rows; ++i)
    result.per_view_rms_px.push_back(per_view.at<double>(i));
  for (int i = 0; i < std::min(9, std_intrinsics.rows); ++i)
    result.parameter_sigma.push_back(std_intrinsics.at<double>(i));
  // The widest angle between two views' board normals (Zhang's degenerate case: parallel boards).
  double normal_spread_deg = 0;
  for (std::size_t a = 0; a < rotations.size(); ++a)
    for (std::size_t b = a + 1; b < rotations.size(); ++b) {
      cv::Mat Ra, Rb;
      cv::Rodrigues(rotations[a], Ra);
      cv::Rodrigues(rotations[b], Rb);
      const double c = Ra.col(2).dot(Rb.col(2));
      normal_spread_deg = std::max(normal_spread_deg, std::acos(std::clamp(c, -1.0, 1.0)) * 180 / M_PI);
    }
  result.normal_spread_deg = normal_spread_deg;
  // With a fixed aspect ratio OpenCV estimates fy and derives fx from it, and reports fx's σ as 0.
  if ((flags & cv::CALIB_FIX_ASPECT_RATIO) && result.parameter_sigma.size() >= 2)
    result.parameter_sigma[0] = result.parameter_sigma[1] * result.camera.fx / result.camera.fy;
  // Views that do not determine the intrinsics still give a small residual: four shots of one board pose a
  // few pixels apart (a hand-held burst) gave fx 613 (the camera's 536) at 0.16 px RMS, a better-looking
  // figure than the 13 proper views' 0.41 px (integrator tryout). Three checks, in this order, as a
  // degenerate fit's σ can be small. First Zhang's degenerate case (Zhang 2000, §3.3): boards all parallel
  // to one another fix no focal length beyond one view's. The burst's normals lie within 0.5–0.7° (0° for
  // rendered ones, whose σ passed: trial 2 gave fx 662 for 536 at σ under 5 %); every 3 of OpenCV's 13 views
  // spread 7.2° or more.
  constexpr double kMinNormalSpreadDeg = 3.0;
  if (!(normal_spread_deg >= kMinNormalSpreadDeg)) {
    char text[256];
    std::snprintf(text, sizeof text,
                  "the views leave the intrinsics undetermined: the board's orientation differs by %.1f° at "
                  "most between them (parallel boards do not fix the focal length); tilt it by 10° or more "
                  "between views",
                  normal_spread_deg);
    result.error = text;
    return result;
  }
  // A degenerate set can also settle on a focal length no lens gives, with a small σ: the burst test's
  // rendered views gave fx 7.8 px at 640 px (a 176° view) with the aspect ratio fixed. A pinhole with
  // Brown's distortion does not describe a view over 160° wide; such a result is refused too.
  const double widest_fov_rad = 2 * std::atan(0.5 * std::max(image_size.width, image_size.height) /
                                              std::min(result.camera.fx, result.camera.fy));
  if (!(widest_fov_rad < 160.0 * M_PI / 180.0)) {
    char text[256];
    std::snprintf(
        text, sizeof text,
        "the views leave the intrinsics undetermined: fx %.1f, fy %.1f px is a %.0f° view, which no "
        "lens this model describes gives; take views with the board tilted in different directions",
        result.camera.fx, result.camera.fy, widest_fov_rad * 180 / M_PI);
    result.error = text;
    return result;
  }
  // Last the spread itself: a σ over 5 % of the focal length, or of the image size for the principal point,
  // is refused, naming it. The photographed burst had σ(fx) 67 px, 11 %; the 13 views give 1.4 px (0.25 %;
  // the thesis' Table 5.1: 4.6 px on 800 at three σ). Not lower: every 3 of the 13 views passes with the full
  // model (the worst σ 2.6 %, fx within 6 % of 536; at 2 %, 17 of 286 triples were refused, fx 534.5 ± 11.1
  // among them: review). With trial 1's model 33 of 286 triples are refused, and its σ says little of its
  // error (accepted triples' fx up to 27 % from 536), which lies in the model's missing distortion.
  constexpr double kMaxRelativeSigma = 0.05;
  const std::pair<const char*, double> spreads[] = {{"fx", result.camera.fx},
                                                    {"fy", result.camera.fy},
                                                    {"cx", double(image_size.width)},
                                                    {"cy", double(image_size.height)}};
  const double values[] = {result.camera.fx, result.camera.fy, result.camera.cx, result.camera.cy};
  for (int i = 0; i < 4 && i < int(result.parameter_sigma.size()); ++i) {
    const double sigma = result.parameter_sigma[i];
    if (std::isfinite(sigma) && sigma <= kMaxRelativeSigma * spreads[i].second) continue;
    char text[256];
    std::snprintf(text, sizeof text,
                  "the views leave the intrinsics too uncertain: %s %.1f ± %.1f px (σ over 5 %% of %s); "
                  "take views with the board tilted in different directions and at different places in the "
                  "image",
                  spreads[i].first, values[i], sigma, i < 2 ? "the focal length" : "the image size");
    result.error = text;
    return result;
  }
  result.ok = true;
  return result;
}

namespace {

template <typename Displacement>
cv::Mat distortion_map(const vision::CameraIntrinsics& camera, Displacement displacement) {
  cv::Mat map(camera.height, camera.width, CV_32F);
  for (int v = 0; v < camera.height; ++v)
    for (int u = 0; u < camera.width; ++u) {
      const double x = (u - camera.cx) / camera.fx, y = (v - camera.cy) / camera.fy;
      const auto [dx, dy] = displacement(x, y, x * x + y * y);
      map.at<float>(v, u) = static_cast<float>(std::hypot(dx * camera.fx, dy * camera.fy));
    }
  return map;
}

}  // namespace

cv::Mat radial_distortion_map_px(const vision::CameraIntrinsics& camera) {
  const auto& k = camera.distortion;
  return distortion_map(camera, [&](double x, double y, double r2) {
    const double scale = r2 * (k[0] + r2 * (k[1] + r2 * k[4]));  // eq. 5.4
    return std::pair{x * scale, y * scale};
  });
}

cv::Mat tangential_distortion_map_px(const vision::CameraIntrinsics& camera) {
  const double p1 = camera.distortion[2], p2 = camera.distortion[3];
  return distortion_map(camera, [&](double x, double y, double r2) {
    return std::pair{2 * p1 * x * y + p2 * (r2 + 2 * x * x),
                     p1 * (r2 + 2 * y * y) + 2 * p2 * x * y};  // eq. 5.5
  });
}

}  // namespace aumer::calib
