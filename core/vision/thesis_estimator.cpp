// The thesis' estimator as it ran: `Homography.m`, Appendix C listing C.3, step by step, with eqs. 6.24–6.25
// for the angles and the one-line lateral position of the listing; then two separate steps, plausibility and
// the runner pair.
// Where the listing is garbled or fixed to its own camera, the choice made is noted at the step.
#include "core/vision/thesis_estimator.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <opencv2/imgproc.hpp>
#include <opencv2/ximgproc.hpp>
#include <vector>

#include "core/vision/ceiling_estimator.h"

namespace aumer::vision {
namespace thesis {

cv::Mat binarise(const cv::Mat& gray, double level, bool thin) {
  // im2bw on uint8 keeps I > level·255 as white; THRESH_BINARY_INV gives 255 exactly where I ≤ level·255.
  cv::Mat features;
  cv::threshold(gray, features, level * 255.0, 255, cv::THRESH_BINARY_INV);
  if (!thin) return features;
  cv::Mat thinned;
  cv::ximgproc::thinning(features, thinned, cv::ximgproc::THINNING_ZHANGSUEN);
  return thinned;
}

HoughTransform hough(const cv::Mat& features) {
  HoughTransform h;
  const double diagonal = std::hypot(features.cols - 1.0, features.rows - 1.0);
  h.rho_max = static_cast<int>(std::ceil(diagonal));
  h.votes = cv::Mat::zeros(2 * h.rho_max + 1, 180, CV_32S);
  double cos_t[180], sin_t[180];
  for (int k = 0; k < 180; ++k) {
    const double t = HoughTransform::theta_deg_of(k) * M_PI / 180.0;
    cos_t[k] = std::cos(t);
    sin_t[k] = std::sin(t);
  }
  for (int y = 0; y < features.rows; ++y) {
    const std::uint8_t* row = features.ptr<std::uint8_t>(y);
    for (int x = 0; x < features.cols; ++x) {
      if (!row[x]) continue;
      for (int k = 0; k < 180; ++k) {
        const int bin = static_cast<int>(std::lround(x * cos_t[k] + y * sin_t[k])) + h.rho_max;
        ++h.votes.at<int>(bin, k);
      }
    }
  }
  return h;
}

std::vector<HoughPeak> houghpeaks(const HoughTransform& h, int num_peaks, int threshold, int nhood_rows,
                                  int nhood_cols) {
  cv::Mat votes = h.votes.clone();
  const int half_rows = nhood_rows / 2, half_cols = nhood_cols / 2;
  std::vector<HoughPeak> peaks;
  while (static_cast<int>(peaks.size()) < num_peaks) {
    // MATLAB's `[~, i] = max(hnew(:))` takes the first maximum in column-major order: among equal votes the
    // lowest θ, then the lowest ρ. (cv::minMaxLoc scans row-major and would take the lowest ρ first.)
    int strongest = 0;
    cv::Point at;
    for (int col = 0; col < votes.cols; ++col)
      for (int row = 0; row < votes.rows; ++row)
        if (votes.at<int>(row, col) > strongest) {
          strongest = votes.at<int>(row, col);
          at = cv::Point(col, row);
        }
    if (strongest < threshold || strongest <= 0) break;
    peaks.push_back({h.rho_of(at.y), HoughTransform::theta_deg_of(at.x), strongest});
    for (int dc = -half_cols; dc <= half_cols; ++dc) {
      int col = at.x + dc;
      int centre_row = at.y;
      if (col < 0 || col >= votes.cols) {
        // θ and θ ± 180° are the same line with ρ negated: the neighbourhood continues mirrored.
        col = col < 0 ? col + votes.cols : col - votes.cols;
        centre_row = votes.rows - 1 - at.y;
      }
      for (int dr = -half_rows; dr <= half_rows; ++dr) {
        const int row = centre_row + dr;
        if (row >= 0 && row < votes.rows) votes.at<int>(row, col) = 0;
      }
    }
  }
  return peaks;
}

std::vector<SlopeLine> slope_filter(const std::vector<HoughPeak>& peaks, double min_abs_slope) {
  std::vector<SlopeLine> lines;
  for (const HoughPeak& p : peaks) {
    const double beta = p.theta_deg * M_PI / 180.0;
    SlopeLine l;
    // M = tan(90° − β) = cot β. At β = 0 MATLAB's tan(π/2) is +1.6e16, so a vertical line sorts last; the
    // listing's B = ρ / cos(90° − β) is then infinite, so intersections use the homogeneous line instead of
    // its x_int = (B_j − B_i)/(M_j − M_i), which is the same point wherever that is finite.
    l.slope = std::abs(std::sin(beta)) < 1e-12 ? 1.633123935319537e16 : std::cos(beta) / std::sin(beta);
    l.intercept = std::abs(std::sin(beta)) < 1e-12 ? HUGE_VAL : p.rho_px / std::sin(beta);
    l.line_px = Eigen::Vector3d(std::cos(beta), std::sin(beta), -p.rho_px);
    l.votes = p.votes;
    if (std::abs(l.slope) > min_abs_slope) lines.push_back(l);
  }
  std::stable_sort(lines.begin(), lines.end(),
                   [](const SlopeLine& a, const SlopeLine& b) { return a.slope < b.slope; });
  return lines;
}

std::optional<VanishingPoint> rms_vanishing_point(const std::vector<SlopeLine>& lines, double x_max,
                                                  double y_min) {
  double sum_x2 = 0, sum_y2 = 0;
  int count = 0;
  for (size_t i = 0; i < lines.size(); ++i)
    for (size_t j = 0; j < i; ++j) {
      const Eigen::Vector3d x = lines[i].line_px.cross(lines[j].line_px);
      if (std::abs(x.z()) < 1e-12) continue;  // parallel: the listing divides by M_j − M_i = 0
      const double x_int = x.x() / x.z(), y_int = x.y() / x.z();
      if (!(x_int >= 0 && x_int <= x_max) || !(y_int > y_min)) continue;
      sum_x2 += x_int * x_int;
      sum_y2 += y_int * y_int;
      ++count;
    }
  if (count == 0) return std::nullopt;
  return VanishingPoint{{std::sqrt(sum_x2 / count), std::sqrt(sum_y2 / count)}, count};
}

double runner_offset_from_camera(const Eigen::Vector3d& n, double lookahead_m,
                                 double ceiling_above_camera_m) {
  // The interpretation plane n·(P − C) = 0 through the hypothetical point P − C = (ΔX, L, h): the listing's
  // Cx = (slope·AA − BB + intercept·CC)/(−slope·f11 + f21 − intercept·f31) solved for the one unknown.
  return -(n.y() * lookahead_m + n.z() * ceiling_above_camera_m) / n.x();
}

}  // namespace thesis

namespace {

// Plausibility, a step after the listing (which has none), as §7.4 reasons: the camera is rigidly mounted,
// so its tilt stays within a degree of the nominal (62.1° ± 0.88° from vertical, Fig. 7.8); a vanishing
// point that is far off comes from artifacts (door frames, shadows, vents), not runners, and gives no pose.
// The tolerance is three times that scatter (EstimatorSettings::thesis_elevation_tolerance_rad): the
// default method's ±10° search let the listing's averaged points through 4–11° off on the hard preset. The
// vanishing point must also lie ahead of the camera and below its optical axis (elevation > 0), where the
// ceiling's forward direction is. Returns the reason when implausible.
std::optional<std::string> implausible_vanishing_point(const EstimatorSettings& settings,
                                                       const CameraAngles& angles,
                                                       const Eigen::Vector2d& vp_px) {
  constexpr double kDeg = 180.0 / M_PI;
  char reason[200];
  if (!(angles.elevation_rad > 0.0)) {
    std::snprintf(reason, sizeof reason,
                  "vanishing point (%.0f, %.0f) px is not ahead of the camera under the ceiling (elevation "
                  "%.1f°)",
                  vp_px.x(), vp_px.y(), angles.elevation_rad * kDeg);
    return std::string(reason);
  }
  if (!(std::abs(angles.elevation_rad - settings.mount.elevation_rad) <=
        settings.thesis_elevation_tolerance_rad)) {
    std::snprintf(reason, sizeof reason,
                  "vanishing point implies a camera elevation of %.1f°, more than %.1f° from the mount's "
                  "%.1f°",
                  angles.elevation_rad * kDeg, settings.thesis_elevation_tolerance_rad * kDeg,
                  settings.mount.elevation_rad * kDeg);
    return std::string(reason);
  }
  return std::nullopt;
}

}  // namespace

PoseEstimate estimate_thesis(const EstimatorSettings& settings, const cv::Mat& gray, ThesisVariant variant) {
  PoseEstimate failure;
  const CameraIntrinsics& camera = settings.camera;
  if (gray.empty() || gray.type() != CV_8UC1 || gray.cols != camera.width || gray.rows != camera.height) {
    failure.error = "image is not 8-bit gray of the configured size";
    return failure;
  }
  // Binarisation: the listing's im2bw(I, .55) and inversion, no thinning; or the chapter's 15 % and thinning.
  const bool chapter = variant == ThesisVariant::kChapter;
  const cv::Mat features = thesis::binarise(gray, chapter ? 0.15 : 0.55, chapter);
  // hough(Iwb), then houghpeaks(H, 6, 'threshold', ceil(0.2*max(H(:))), 'NhoodSize', [39 15]).
  const thesis::HoughTransform h = thesis::hough(features);
  double strongest = 0;
  cv::minMaxLoc(h.votes, nullptr, &strongest);
  const int peak_threshold = static_cast<int>(std::ceil(0.2 * strongest));
  const std::vector<thesis::HoughPeak> peaks = thesis::houghpeaks(h, 6, peak_threshold, 39, 15);
  // Keep |M| > 1.25, sorted by M.
  const std::vector<thesis::SlopeLine> lines = thesis::slope_filter(peaks, 1.25);
  if (lines.size() < 2) {
    failure.error = "fewer than two steep lines among the Hough peaks";
    return failure;
  }
  // Candidates with 0 ≤ x ≤ 640 and y > 240. The listing's camera is the thesis' 320 × 240 one with its
  // principal point at (180, 120): y > 240 is below the bottom row, where a camera tilted up sees the
  // ceiling's forward direction, and x ≤ 640 is two image widths. Both bounds scale with the configured size.
  const std::optional<thesis::VanishingPoint> vp =
      thesis::rms_vanishing_point(lines, 640.0 * camera.width / 320.0, 240.0 * camera.height / 240.0);
  if (!vp) {
    failure.error = "no pair of lines meets below the image (no vanishing-point candidate)";
    return failure;
  }
  const Eigen::Vector2d vp_px = vp->px;
  // Eqs. 6.24–6.25 with zero skew: ψ = atan(α_v / (v_v − v_0)), θ = atan((u_v − u_0)·sin ψ / α_u).
  // In OpenCV's frame the vanishing direction is K⁻¹·(u_v, v_v, 1).
  // The listing assumes zero roll; aumer turns its lines and vanishing point back by the mount's roll
  // (CameraMount::roll_rad) after the Hough step, which is the listing's own (0 by default: no change).
  const LevelCamera level(camera, settings.mount.roll_rad);
  const Eigen::Vector2d vp_level =
      level.level({(vp_px.x() - camera.cx) / camera.fx, (vp_px.y() - camera.cy) / camera.fy});
  const Eigen::Vector3d vp_direction(vp_level.x(), vp_level.y(), 1.0);
  // Pixel lines to normalised lines: l_n = Kᵀ·l_px.
  auto to_normalized = [&](const Eigen::Vector3d& l) {
    const Eigen::Vector3d n = level.level_line(
        Eigen::Vector3d(l.x() * camera.fx, l.y() * camera.fy, l.x() * camera.cx + l.y() * camera.cy + l.z()));
    return Eigen::Vector3d(n / n.head<2>().norm());
  };
  const CameraAngles angles = camera_angles_from_vanishing_direction(vp_direction);
  if (const std::optional<std::string> reason = implausible_vanishing_point(settings, angles, vp_px)) {
    failure.error = *reason;
    return failure;
  }
  // The lateral position from one line, B(1) (the first in ascending slope), and the known ceiling distance
  // Cz, at the look-ahead Cy (eqs. 6.26–6.50 reduced to the one unknown Cx). The listing's origin is on the
  // runner it sees; aumer's is the corridor centreline, so which runner B(1) is follows from which side of
  // the camera its plane meets the ceiling. (The listing's `slope = -W(1)` is garbled: W is never defined;
  // M(1), the slope that goes with B(1), is what the formula needs.)
  const Eigen::Matrix3d R = camera_rotation_in_world(angles.yaw_rad, angles.elevation_rad);
  RunnerLine seen;
  seen.line = to_normalized(lines.front().line_px);
  seen.samples = lines.front().votes;
  const double h_m = settings.ceiling.ceiling_above_camera_m, d_p = settings.ceiling.runner_spacing_m;
  const double offset_m = thesis::runner_offset_from_camera(R * seen.line, settings.lookahead_m, h_m);
  if (!std::isfinite(offset_m)) {
    failure.error = "the first steep line gives no lateral position";
    return failure;
  }
  const bool left_runner = offset_m < 0;
  seen.ceiling_x_over_h = offset_m / h_m;
  const double camera_x_m = (left_runner ? -0.5 * d_p : 0.5 * d_p) - offset_m;
  const VehicleLateral vehicle = vehicle_from_camera(angles.yaw_rad, camera_x_m, settings.mount);
  PoseEstimate pose;
  // Runner pair, a step after the listing (EstimatorSettings::thesis_runner_pair_check): the listing trusts
  // B(1) to be a runner; here another steep line must meet the ceiling one spacing from it, on the side the
  // listing's choice of runner implies (the other side of the camera), within the ceiling tolerance (a
  // spacing error e means, to first order, the same relative error of a ceiling distance measured from the
  // pair). The tolerance holds whatever min_confidence is; the confidence then refuses more. The pose stays
  // the listing's.
  pose.confidence = 1.0;  // the listing has no measure of support: any answer it gives, it gives as sure
  if (settings.thesis_runner_pair_check) {
    // A runner is a thin dark line on light tiles: its Hough cell outvotes the cells 6 ρ bins to either side
    // (the tiles beside it) by more than two to one. The edge of a dark region (a vent, a wall at the
    // threshold) does not: the region's side votes as much. Checked for B(1) and for a partner read from
    // the votes below (corridor frame 56: B(1) on a vent's edge, a line 0.91 m from it, 0.50 m off).
    // The Hough cell (row, column) of a pixel line a·x + b·y + c = 0, on MATLAB's axes (cos θ ≥ 0).
    const auto cell_of = [&](Eigen::Vector3d l_px) {
      l_px /= (l_px.x() >= 0 ? 1.0 : -1.0) * l_px.head<2>().norm();
      return std::pair<int, int>(
          static_cast<int>(std::lround(-l_px.z())) + h.rho_max,
          static_cast<int>(std::lround(std::atan2(l_px.y(), l_px.x()) * 180.0 / M_PI)) + 90);
    };
    const auto stands_out = [&](int row, int col) {
      const auto votes_at = [&](int r) { return r >= 0 && r < h.votes.rows ? h.votes.at<int>(r, col) : 0; };
      return 2 * std::max(votes_at(row - 6), votes_at(row + 6)) < votes_at(row);
    };
    {
      const auto [row, col] = cell_of(lines.front().line_px);
      if (col >= 0 && col < h.votes.cols && !stands_out(row, col)) {
        failure.error = "no runner pair: the first steep line is the edge of a dark region, not a thin line";
        failure.confidence = 0.0;
        return failure;
      }
    }
    const double tolerance = settings.ceiling.ceiling_tolerance;
    double best_error = std::numeric_limits<double>::infinity();
    std::optional<RunnerLine> partner;
    // A candidate partner: kept when its spacing from B(1) is the best yet.
    const auto consider = [&](RunnerLine other) {
      const double other_offset_m =
          thesis::runner_offset_from_camera(R * other.line, settings.lookahead_m, h_m);
      // The listing names B(1)'s runner by its side of the camera, which holds only with the camera between
      // the runners: the partner must be on the other side (a wall line 0.88 m from a door frame's, both to
      // the left, passed the spacing alone and put the robot 0.86 m off, on the wall).
      if (!std::isfinite(other_offset_m) || (other_offset_m < 0) == left_runner) return;
      const double spacing_m = left_runner ? other_offset_m - offset_m : offset_m - other_offset_m;
      const double error = spacing_m / d_p - 1.0;
      if (std::abs(error) < std::abs(best_error)) {
        best_error = error;
        other.ceiling_x_over_h = other_offset_m / h_m;
        partner = other;
      }
    };
    for (size_t i = 1; i < lines.size(); ++i) {
      RunnerLine other;
      other.line = to_normalized(lines[i].line_px);
      other.samples = lines[i].votes;
      consider(other);
    }
    // The other runner is often not among the six peaks: at heading 0 in the thesis' lab three cross tees
    // take three of them and the right runner is the seventh (the console refused the start pose, frame
    // after frame, where the listing's own pose was right). So where the partner should be, the line one
    // spacing from B(1) on the ceiling through the same vanishing direction, the Hough votes are read too:
    // the strongest cell within ±3 ρ bins and ±2° of it, if it reaches the listing's own peak threshold and
    // half of B(1)'s votes, and stands out as a line.
    if (!partner || !(std::abs(best_error) <= tolerance)) {
      const double expected_offset_m = offset_m + (left_runner ? d_p : -d_p);
      // The plane through the camera and the ceiling line X − X_c = expected, Z = h along Y_w: its world
      // normal is (−h, 0, expected); in the camera l_n = Rᵀ·n, and in pixels l_px = K⁻ᵀ·l_n.
      const Eigen::Vector3d l_level = R.transpose() * Eigen::Vector3d(-h_m, 0.0, expected_offset_m);
      const Eigen::Vector2d ab = level.camera(l_level.head<2>());  // back to the camera's own frame
      const Eigen::Vector3d l_n(ab.x(), ab.y(), l_level.z());
      const Eigen::Vector3d l_px(l_n.x() / camera.fx, l_n.y() / camera.fy,
                                 l_n.z() - l_n.x() * camera.cx / camera.fx - l_n.y() * camera.cy / camera.fy);
      if (std::abs(l_px.x()) > 1e-12 * l_px.head<2>().norm()) {  // steep: θ well inside (−90°, 90°)
        const auto [centre_row, centre_col] = cell_of(l_px);
        int best_votes = 0, best_row = -1, best_col = -1;
        for (int col = std::max(0, centre_col - 2); col <= std::min(h.votes.cols - 1, centre_col + 2); ++col)
          for (int row = std::max(0, centre_row - 3); row <= std::min(h.votes.rows - 1, centre_row + 3);
               ++row)
            if (h.votes.at<int>(row, col) > best_votes) {
              best_votes = h.votes.at<int>(row, col);
              best_row = row;
              best_col = col;
            }
        // A line, not the inside of a dark blob (a wall at the threshold votes for every cell across it): the
        // votes 6 ρ bins to either side, on the tiles beside a runner, are under half of the cell's.
        if (best_row >= 0 && stands_out(best_row, best_col) &&
            best_votes >= std::max(peak_threshold, lines.front().votes / 2)) {
          const double beta = thesis::HoughTransform::theta_deg_of(best_col) * M_PI / 180.0;
          RunnerLine other;
          other.line = to_normalized(Eigen::Vector3d(std::cos(beta), std::sin(beta), -h.rho_of(best_row)));
          other.samples = best_votes;
          consider(other);
        }
      }
    }
    pose.confidence = partner ? std::exp(-std::log(2.0) * std::pow(best_error / tolerance, 2)) : 0.0;
    if (!partner || !(std::abs(best_error) <= tolerance) || pose.confidence < settings.min_confidence) {
      char reason[200];
      if (partner && std::abs(best_error) <= tolerance)
        std::snprintf(reason, sizeof reason,
                      "low confidence %.2f: the runner pair meets the ceiling %.2f m apart against %.2f m, "
                      "below the minimum %.2f",
                      pose.confidence, (1.0 + best_error) * d_p, d_p, settings.min_confidence);
      else if (partner)
        std::snprintf(reason, sizeof reason,
                      "no runner pair: the nearest steep line to the first meets the ceiling %.2f m from it, "
                      "not %.2f m ± %.0f %% (confidence %.2f)",
                      (1.0 + best_error) * d_p, d_p, 100 * tolerance, pose.confidence);
      else
        std::snprintf(
            reason, sizeof reason,
            "no runner pair: no other steep line meets the ceiling on the other side of the camera");
      failure.error = reason;
      failure.confidence = pose.confidence;
      return failure;
    }
    (left_runner ? pose.right : pose.left) = *partner;
  }
  pose.ok = true;
  pose.ceiling_above_camera_m = h_m;  // known, not measured, in the listing
  // The hypothetical points of §6.5.3, one on each runner lookahead_m ahead of the camera, where the pose
  // puts them (the overlay and the session log mark them).
  auto project = [&](double runner_x_m) {
    const Eigen::Vector3d c =
        R.transpose() * Eigen::Vector3d(runner_x_m - camera_x_m, settings.lookahead_m, h_m);
    return level.normalized_to_pixel(c.head<2>() / c.z());
  };
  pose.hypothetical_left_px = project(-0.5 * d_p);
  pose.hypothetical_right_px = project(0.5 * d_p);
  pose.camera_yaw_rad = angles.yaw_rad;
  pose.elevation_rad = angles.elevation_rad;
  pose.heading_rad = vehicle.heading_rad;
  pose.camera_lateral_m = camera_x_m;
  pose.lateral_m = vehicle.lateral_m;
  pose.vp_normalized = vp_direction.head<2>();
  pose.vp_px = vp_px;
  (left_runner ? pose.left : pose.right) = seen;
  pose.lines = static_cast<int>(lines.size());
  return pose;
}

}  // namespace aumer::vision
