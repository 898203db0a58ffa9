// The team's ceiling pose estimator and the shared pose recovery; see ceiling_estimator.h.
//
// Why not the thesis' pipeline (§6.5.1, its weaknesses in §7.4 and §8.3):
//  - No binarisation: edges come from the image gradient with a threshold set by the image's own noise
//    level, so exposure, gradients and shadows move nothing.
//  - Lines through the vanishing point are a one-parameter family (the §8.3.2 "ridge" in Hough space). With
//    the mount's roll taken out (LevelCamera), that parameter is the ceiling X/h where a line's plane meets
//    the ceiling, so one 1-D histogram of edge pixels replaces the 2-D Hough search, and opposite-polarity
//    edge pairs mark dark runners.
//  - Lines are refined to sub-pixel accuracy from intensity profiles across them (the darkness centroid of
//    each row is unbiased for area-sampled images), not read off a 1° × 1 px grid.
//  - The vanishing point is the exact intersection of the two refined runner lines, or a least-squares point
//    over all edge pixels, never an average of pairwise intersections.
//  - The runner pair is chosen by the known spacing and the nominal ceiling distance, so tile seams, wall
//    edges, light panels and cable trays that also point at the vanishing point are not taken for runners.
#include "core/vision/ceiling_estimator.h"

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <climits>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <opencv2/imgproc.hpp>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace aumer::vision {
namespace {

constexpr double kHistogramRange = 1.6;  // |X/h| searched: a 2 m wide corridor at 2 m is ±0.5 plus offsets
constexpr double kHistogramBin = 0.002;
constexpr int kHistogramBins = static_cast<int>(2 * kHistogramRange / kHistogramBin);
constexpr int kReservedEdges = 16000;  // a typical 640 × 480 frame; the vector grows beyond
// How far (ceiling X/h) a tracked runner may be from where the prior puts it: what the odometry cannot
// explain between two frames.
constexpr double kTrackingWindow = 0.06;

// std::lround, exactly (half-way cases away from zero; any |x| < 2⁶³), without its library call: x86-64's
// baseline has no instruction for it, and the runner walk rounds four times per image row.
long round_to_nearest(double x) {
  long t = static_cast<long>(x);                       // toward zero
  const double fraction = x - static_cast<double>(t);  // exact: x and t share sign and binade or t = 0
  if (fraction >= 0.5)
    ++t;
  else if (fraction <= -0.5)
    --t;
  return t;
}

// float → int toward zero for a value that may be out of int's range (where the result is then unused): the
// SSE conversion gives INT_MIN there, where a cast would be undefined.
inline int truncate_to_int(float x) {
#if defined(__SSE2__)
  return _mm_cvttss_si32(_mm_set_ss(x));
#else
  return x > -2147483520.0f && x < 2147483520.0f ? static_cast<int>(x) : INT_MIN;
#endif
}

Eigen::Vector3d normalized_line(const Eigen::Vector3d& l) {
  return l / l.head<2>().norm();
}

// Plane of the lines parallel to Y_w through ceiling X/h = r, as an image line in normalised coordinates.
Eigen::Vector3d line_for_ceiling_x(const Eigen::Matrix3d& camera_in_world, double r) {
  return normalized_line(camera_in_world.transpose() * Eigen::Vector3d(1.0, 0.0, -r));
}

// How well two lines look like runners, 0–1: continuous over their length in view (full marks from 70 %),
// and straight — a runner's centres scatter by about 0.1 px about its line; a line blended with a seam a few
// centimetres away bends and scatters by half a pixel and more.
double line_support(const RunnerLine& left, const RunnerLine& right) {
  const double continuity = std::min(1.0, std::min(left.coverage, right.coverage) / 0.7);
  const double excess_px = std::max(0.0, std::max(left.rms_px, right.rms_px) - 0.3);
  return continuity * std::exp(-std::pow(excess_px / 0.15, 2));
}

// Weighted total-least-squares line through points, with iterative rejection of outliers (signs, fixtures,
// gaps). Returns the line, the inlier count and the inliers' RMS distance in the units of the points.
struct LineFit {
  Eigen::Vector3d line;
  int inliers;
  double rms;
};
std::optional<LineFit> fit_line_robust(const std::vector<Eigen::Vector2d>& points,
                                       const std::vector<double>& weights, double min_tolerance) {
  std::vector<char> inlier(points.size(), 1);
  LineFit fit{};
  for (int iteration = 0; iteration < 4; ++iteration) {
    double wsum = 0;
    Eigen::Vector2d mean = Eigen::Vector2d::Zero();
    for (size_t i = 0; i < points.size(); ++i)
      if (inlier[i]) {
        wsum += weights[i];
        mean += weights[i] * points[i];
      }
    if (wsum <= 0) return std::nullopt;
    mean /= wsum;
    Eigen::Matrix2d scatter = Eigen::Matrix2d::Zero();
    for (size_t i = 0; i < points.size(); ++i)
      if (inlier[i]) {
        const Eigen::Vector2d d = points[i] - mean;
        scatter += weights[i] * d * d.transpose();
      }
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> solver(scatter);
    const Eigen::Vector2d normal = solver.eigenvectors().col(0);
    fit.line = Eigen::Vector3d(normal.x(), normal.y(), -normal.dot(mean));
    std::vector<double> residuals;
    residuals.reserve(points.size());
    for (const auto& p : points)
      residuals.push_back(std::abs(fit.line.head<2>().dot(p) + fit.line.z()));
    std::vector<double> sorted;
    for (size_t i = 0; i < points.size(); ++i)
      if (inlier[i]) sorted.push_back(residuals[i]);
    std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
    const double tolerance = std::max(min_tolerance, 3.0 * 1.4826 * sorted[sorted.size() / 2]);
    int count = 0;
    double sum_sq = 0;
    for (size_t i = 0; i < points.size(); ++i) {
      inlier[i] = residuals[i] <= tolerance;
      if (inlier[i]) {
        ++count;
        sum_sq += residuals[i] * residuals[i];
      }
    }
    if (count < 2) return std::nullopt;
    fit.inliers = count;
    fit.rms = std::sqrt(sum_sq / count);
  }
  return fit;
}

}  // namespace

std::optional<EstimatorMethod> parse_estimator_method(const std::string& name) {
  if (name == "default" || name == "profile") return EstimatorMethod::kDefault;
  if (name == "thesis") return EstimatorMethod::kThesis;
  if (name == "thesis-chapter") return EstimatorMethod::kThesisChapter;
  return std::nullopt;
}

const char* to_string(EstimatorMethod method) {
  switch (method) {
    case EstimatorMethod::kThesis:
      return "thesis";
    case EstimatorMethod::kThesisChapter:
      return "thesis-chapter";
    default:
      return "default";
  }
}

TrackingPrior PoseEstimate::predict(double camera_yaw_change_rad, double camera_lateral_change_m,
                                    const CeilingModel& ceiling) const {
  const double h = ceiling_above_camera_m > 0 ? ceiling_above_camera_m : ceiling.ceiling_above_camera_m;
  const double shift = camera_lateral_change_m / h;
  return {camera_yaw_rad + camera_yaw_change_rad, elevation_rad, left.ceiling_x_over_h - shift,
          right.ceiling_x_over_h - shift};
}

PoseEstimate pose_from_runner_lines(const EstimatorSettings& settings, const RunnerLine& left_in,
                                    const RunnerLine& right_in, const Eigen::Vector3d& vp_direction) {
  PoseEstimate pose;
  const CameraAngles angles = camera_angles_from_vanishing_direction(vp_direction);  // eqs. 6.24–6.25
  const Eigen::Matrix3d camera_in_world = camera_rotation_in_world(angles.yaw_rad, angles.elevation_rad);
  RunnerLine left = left_in, right = right_in;
  // Each line's plane has the world normal R·l ∝ (1, n_y, −X/h); n_y is zero when the line passes through
  // the vanishing point (always for the default method).
  auto ceiling_x = [&](const Eigen::Vector3d& line) {
    const Eigen::Vector3d n = camera_in_world * line;
    return -n.z() / n.x();
  };
  left.ceiling_x_over_h = ceiling_x(left.line);
  right.ceiling_x_over_h = ceiling_x(right.line);
  if (left.ceiling_x_over_h > right.ceiling_x_over_h) std::swap(left, right);
  const double separation = right.ceiling_x_over_h - left.ceiling_x_over_h;
  const double spacing = settings.ceiling.runner_spacing_m;
  if (!(separation > 1e-6)) {
    pose.error = "the two runner lines coincide";
    return pose;
  }
  // §6.5.3 in closed form: X_left − X_c = h·r_left and X_right − X_c = h·r_right with X_right − X_left = d_p.
  const double ceiling_m = spacing / separation;
  const double camera_x_m = -0.5 * spacing - ceiling_m * left.ceiling_x_over_h;
  const double nominal = settings.ceiling.ceiling_above_camera_m;
  pose.ceiling_above_camera_m = ceiling_m;
  if (std::abs(ceiling_m / nominal - 1.0) > settings.ceiling.ceiling_tolerance) {
    char text[160];
    std::snprintf(text, sizeof text, "runner pair implies a ceiling %.2f m above the camera, nominal %.2f m",
                  ceiling_m, nominal);
    pose.error = text;
    return pose;
  }
  // Vehicle from camera (eqs. 6.51–6.54, 6.68): θ = yaw_c − pan; t_r = t_c − R_z(θ)·t_c^r.
  const VehicleLateral vehicle = vehicle_from_camera(angles.yaw_rad, camera_x_m, settings.mount);
  pose.ok = true;
  pose.camera_yaw_rad = angles.yaw_rad;
  pose.elevation_rad = angles.elevation_rad;
  pose.heading_rad = vehicle.heading_rad;
  pose.camera_lateral_m = camera_x_m;
  pose.lateral_m = vehicle.lateral_m;
  Eigen::Vector3d d = vp_direction;
  if (d.z() < 0) d = -d;
  pose.vp_normalized = d.head<2>() / d.z();
  const LevelCamera camera(settings.camera, settings.mount.roll_rad);
  pose.vp_px = camera.normalized_to_ideal_pixel(pose.vp_normalized);
  pose.left = left;
  pose.right = right;
  pose.lines = 2;
  // Hypothetical points (§6.5.3): on each runner, lookahead ahead of the camera along Y_w.
  auto project = [&](double runner_x_m) {
    const Eigen::Vector3d world(runner_x_m - camera_x_m, settings.lookahead_m, ceiling_m);
    const Eigen::Vector3d c = camera_in_world.transpose() * world;
    return camera.normalized_to_pixel(c.head<2>() / c.z());
  };
  pose.hypothetical_left_px = project(-0.5 * spacing);
  pose.hypothetical_right_px = project(0.5 * spacing);
  return pose;
}

CeilingEstimator::CeilingEstimator(const EstimatorSettings& settings)
    : settings_(settings), camera_(settings.camera, settings.mount.roll_rad) {
  const LevelCamera& camera = camera_;
  normalized_.resize(static_cast<size_t>(camera.lens().width) * camera.lens().height);
  for (int v = 0; v < camera.lens().height; ++v)
    for (int u = 0; u < camera.lens().width; ++u) {
      const Eigen::Vector2d q = camera.pixel_to_normalized({double(u), double(v)});
      normalized_[size_t(v) * camera.lens().width + u] = cv::Vec2f(float(q.x()), float(q.y()));
    }
  edges_.reserve(kReservedEdges);
}

bool CeilingEstimator::extract_edges(const cv::Mat& gray, std::string& error) {
  cv::GaussianBlur(gray, blurred_, cv::Size(3, 3), 0.8);
  cv::spatialGradient(blurred_, gradient_x_, gradient_y_, 3);
  const int width = gray.cols, height = gray.rows;
  // Noise level from the median gradient: most of a ceiling is flat tile, so the median is the noise.
  std::array<int, 256> histogram{};
  int sampled = 0;
  for (int v = 1; v < height - 1; v += 3) {
    const short* gx = gradient_x_.ptr<short>(v);
    const short* gy = gradient_y_.ptr<short>(v);
    for (int u = 1; u < width - 1; u += 3) {
      ++histogram[std::min(255, (std::abs(gx[u]) + std::abs(gy[u])) / 4)];
      ++sampled;
    }
  }
  int median = 0;
  for (int count = 0; median < 255 && count + histogram[median] < sampled / 2; ++median)
    count += histogram[median];
  const double median_l1 = 4.0 * median + 2.0;
  const double threshold_l1 = std::max(24.0, 4.0 * median_l1);
  contrast_floor_ = std::max(10.0, 0.3 * median_l1);
  tracking_ready_ = true;

  edges_.clear();
  const auto threshold_sq = static_cast<int>(0.5 * threshold_l1 * threshold_l1);  // L2² ≈ L1²/2 on diagonals
  for (int v = 2; v < height - 2; v += 2) {  // every other row: lines are long, and precision comes later
    const short* gx = gradient_x_.ptr<short>(v);
    const short* gy = gradient_y_.ptr<short>(v);
    const short* gx_up = gradient_x_.ptr<short>(v - 1);
    const short* gy_up = gradient_y_.ptr<short>(v - 1);
    const short* gx_dn = gradient_x_.ptr<short>(v + 1);
    const short* gy_dn = gradient_y_.ptr<short>(v + 1);
    for (int u = 2; u < width - 2; ++u) {
      const int ax = gx[u], ay = gy[u];
      const int m = ax * ax + ay * ay;
      if (m < threshold_sq) continue;
      // Non-maximum suppression across the edge (horizontal, vertical or diagonal neighbours).
      auto mag = [](int x, int y) { return x * x + y * y; };
      int m1, m2;
      const int abs_x = std::abs(ax), abs_y = std::abs(ay);
      if (abs_x > 2 * abs_y) {
        m1 = mag(gx[u - 1], gy[u - 1]);
        m2 = mag(gx[u + 1], gy[u + 1]);
      } else if (abs_y > 2 * abs_x) {
        m1 = mag(gx_up[u], gy_up[u]);
        m2 = mag(gx_dn[u], gy_dn[u]);
      } else if ((ax > 0) == (ay > 0)) {
        m1 = mag(gx_up[u - 1], gy_up[u - 1]);
        m2 = mag(gx_dn[u + 1], gy_dn[u + 1]);
      } else {
        m1 = mag(gx_up[u + 1], gy_up[u + 1]);
        m2 = mag(gx_dn[u - 1], gy_dn[u - 1]);
      }
      if (m < m1 || m <= m2) continue;
      // Directions in normalised coordinates through the local Jacobian of the undistortion table.
      const size_t i = size_t(v) * width + u;
      const cv::Vec2f du = 0.5f * (normalized_[i + 1] - normalized_[i - 1]);
      const cv::Vec2f dv = 0.5f * (normalized_[i + width] - normalized_[i - width]);
      const float tx_img = -float(ay), ty_img = float(ax);
      float tx = du[0] * tx_img + dv[0] * ty_img, ty = du[1] * tx_img + dv[1] * ty_img;
      float gxn = du[0] * float(ax) + dv[0] * float(ay), gyn = du[1] * float(ax) + dv[1] * float(ay);
      const float tn = std::sqrt(tx * tx + ty * ty), gn = std::sqrt(gxn * gxn + gyn * gyn);
      if (tn <= 0 || gn <= 0) continue;
      const float magnitude = std::sqrt(float(m));
      edges_.push_back({normalized_[i][0], normalized_[i][1], tx / tn, ty / tn, gxn / gn, gyn / gn,
                        std::min(magnitude, float(4.0 * threshold_l1))});
    }
  }
  if (edges_.size() < 20) {
    error = "no line features: the image is blank, dark or out of focus";
    return false;
  }
  return true;
}

std::optional<Eigen::Vector2d> CeilingEstimator::vote_vanishing_point() const {
  // Accumulator over (elevation, tan yaw): for each elevation bin the vanishing point lies on the row
  // y = tan(elevation) (eq. 6.21), where each edge's line crosses it at x; tan(yaw) = x·cos(elevation).
  const double e0 = settings_.mount.elevation_rad;
  const double e_range = settings_.elevation_search_rad;
  // Coarse on purpose: the least-squares refinement that follows gives the precision.
  constexpr double kElevationStep = 1.0 * M_PI / 180.0;
  const int n_e = 2 * static_cast<int>(std::ceil(e_range / kElevationStep)) + 1;
  const double tan_max = std::tan(settings_.max_camera_yaw_rad);
  constexpr double kTanStep = 0.012;
  const int n_t = 2 * static_cast<int>(std::ceil(tan_max / kTanStep)) + 1;
  // Each row has a spare cell past its last column (see below); row k starts at k·row_cells.
  const size_t row_cells = size_t(n_t) + 1;
  std::vector<float> votes(size_t(n_e) * row_cells, 0.0f);
  std::vector<float> row_y(n_e), row_cos(n_e);
  for (int k = 0; k < n_e; ++k) {
    const double e = e0 + (k - n_e / 2) * kElevationStep;
    row_y[k] = std::tan(e);
    row_cos[k] = std::cos(e);
  }
  // A vote needs only a sample of the edges: at most ~1500 of them.
  const size_t stride = std::max<size_t>(1, edges_.size() / 1500);
  const float half_bins = 0.5f * float(n_t - 1) + 0.5f;  // + 0.5 rounds by truncation below
  for (size_t i = 0; i < edges_.size(); i += stride) {
    const Edge& edge = edges_[i];
    if (std::abs(edge.ty) < 0.3f) continue;  // near-horizontal lines cross the horizon row far away
    const float slope = edge.tx / edge.ty;
    int k = 0;
#if defined(__SSE2__)
    // Four rows at a time: the same single-precision operations in the same order as the loop below, so
    // the same cells; only the adds stay one by one.
    const __m128 edge_x = _mm_set1_ps(edge.x), edge_y = _mm_set1_ps(edge.y), edge_slope = _mm_set1_ps(slope);
    const __m128 per_step = _mm_set1_ps(float(1.0 / kTanStep)), half = _mm_set1_ps(half_bins);
    const __m128 columns = _mm_set1_ps(float(n_t));
    const __m128i spare = _mm_set1_epi32(n_t);
    for (; k + 4 <= n_e; k += 4) {
      const __m128 x =
          _mm_add_ps(edge_x, _mm_mul_ps(_mm_sub_ps(_mm_loadu_ps(&row_y[k]), edge_y), edge_slope));
      const __m128 t = _mm_add_ps(_mm_mul_ps(_mm_mul_ps(x, _mm_loadu_ps(&row_cos[k])), per_step), half);
      const __m128i inside =
          _mm_castps_si128(_mm_and_ps(_mm_cmpge_ps(t, _mm_setzero_ps()), _mm_cmplt_ps(t, columns)));
      const __m128i column =
          _mm_or_si128(_mm_and_si128(inside, _mm_cvttps_epi32(t)), _mm_andnot_si128(inside, spare));
      alignas(16) std::int32_t cell[4];
      _mm_store_si128(reinterpret_cast<__m128i*>(cell), column);
      for (int j = 0; j < 4; ++j)
        votes[size_t(k + j) * row_cells + size_t(cell[j])] += edge.weight;
    }
#endif
    for (; k < n_e; ++k) {
      const float x = edge.x + (row_y[k] - edge.y) * slope;
      const float t = x * row_cos[k] * float(1.0 / kTanStep) + half_bins;
      // Outside the yaw range the vote goes to the row's spare cell: a select, not a branch that mispredicts
      // wherever a line leaves the range part-way down the rows (and one spare per row, so that those adds
      // do not queue on one cell).
      const bool inside = t >= 0.0f && t < float(n_t);
      votes[size_t(k) * row_cells + size_t(inside ? truncate_to_int(t) : n_t)] += edge.weight;
    }
  }
  // Smooth 3 × 3 and take the peak.
  double best = 0;
  int best_k = -1, best_t = -1;
  for (int k = 1; k < n_e - 1; ++k)
    for (int t = 1; t < n_t - 1; ++t) {
      double s = 0;
      for (int dk = -1; dk <= 1; ++dk)
        for (int dt = -1; dt <= 1; ++dt)
          s += votes[size_t(k + dk) * row_cells + t + dt] * (dk == 0 ? 2 : 1) * (dt == 0 ? 2 : 1);
      if (s > best) {
        best = s;
        best_k = k;
        best_t = t;
      }
    }
  if (best_k < 0) return std::nullopt;
  const double tan_yaw = (best_t - n_t / 2) * kTanStep;
  return Eigen::Vector2d(tan_yaw / row_cos[best_k], row_y[best_k]);
}

Eigen::Vector2d CeilingEstimator::refine_vanishing_point(Eigen::Vector2d vp, double tolerance_rad) const {
  // Least squares: minimise Σ w·(angle between each edge's line and the direction to the point)².
  for (int iteration = 0; iteration < 4; ++iteration) {
    const double tol = std::sin(tolerance_rad * (iteration < 2 ? 1.0 : 0.6));
    Eigen::Matrix2d A = Eigen::Matrix2d::Zero();
    Eigen::Vector2d b = Eigen::Vector2d::Zero();
    int used = 0;
    // A sample of ~2000 edges fixes the point well enough: the runners' own lines give the final one.
    const size_t stride = std::max<size_t>(1, edges_.size() / 2000);
    for (size_t i = 0; i < edges_.size(); i += stride) {
      const Edge& edge = edges_[i];
      const Eigen::Vector2d p(edge.x, edge.y);
      const Eigen::Vector2d to_vp = vp - p;
      const double distance = to_vp.norm();
      if (distance < 1e-6) continue;
      const Eigen::Vector2d n(-edge.ty, edge.tx);
      if (std::abs(n.dot(to_vp)) > tol * distance) continue;
      const double w = edge.weight / (distance * distance);
      A += w * n * n.transpose();
      b += w * n * n.dot(p);
      ++used;
    }
    if (used < 10) break;
    // A weak prior on the elevation (eq. 6.21: the row y = tan(elevation)): when every supporting line
    // points the same way (runner, wall edge and door lintel on one side) the point is ill-conditioned
    // along them, and the nominal elevation settles it; with lines on both sides it moves nothing.
    const double prior_weight = 0.02 * A.trace();
    A(1, 1) += prior_weight;
    b(1) += prior_weight * std::tan(settings_.mount.elevation_rad);
    vp = A.ldlt().solve(b);
  }
  return vp;
}

std::vector<CeilingEstimator::Candidate> CeilingEstimator::runner_candidates(
    const Eigen::Vector2d& vp, const TrackingPrior* prior) const {
  const CameraAngles angles = camera_angles_from_vanishing_direction(Eigen::Vector3d(vp.x(), vp.y(), 1.0));
  const Eigen::Matrix3d R = camera_rotation_in_world(angles.yaw_rad, angles.elevation_rad);
  std::vector<float> negative(kHistogramBins, 0.0f), positive(kHistogramBins, 0.0f);
  const double tol = std::sin(2.5 * M_PI / 180.0);
  for (const Edge& edge : edges_) {
    const Eigen::Vector2d p(edge.x, edge.y);
    const Eigen::Vector2d to_vp = vp - p;
    const double distance = to_vp.norm();
    if (std::abs(-edge.ty * to_vp.x() + edge.tx * to_vp.y()) > tol * distance) continue;
    const Eigen::Vector3d w = R * Eigen::Vector3d(p.x(), p.y(), 1.0);
    if (w.z() <= 1e-6) continue;
    const double r = w.x() / w.z();
    // Polarity: does intensity rise towards larger X? ∇r = (R0·w_z − R2·w_x) / w_z² (first two columns).
    const double drx = (R(0, 0) * w.z() - R(2, 0) * w.x()), dry = (R(0, 1) * w.z() - R(2, 1) * w.x());
    const double rising = drx * edge.gx + dry * edge.gy;
    const int bin = static_cast<int>(std::floor((r + kHistogramRange) / kHistogramBin));
    if (bin < 0 || bin >= kHistogramBins) continue;
    (rising > 0 ? positive : negative)[bin] += edge.weight;
  }
  // A dark runner is a falling edge followed, within its width plus the edge spread of thin far rows, by a
  // rising one: score(c) = min(falling mass in [c − k, c], rising mass in [c, c + k]).
  const double h = settings_.ceiling.ceiling_above_camera_m;
  const int k = std::max(
      3,
      static_cast<int>(std::ceil((0.5 * settings_.ceiling.max_runner_width_m / h + 0.012) / kHistogramBin)));
  std::vector<double> neg_prefix(kHistogramBins + 1, 0.0), pos_prefix(kHistogramBins + 1, 0.0);
  for (int i = 0; i < kHistogramBins; ++i) {
    neg_prefix[i + 1] = neg_prefix[i] + negative[i];
    pos_prefix[i + 1] = pos_prefix[i] + positive[i];
  }
  std::vector<double> score(kHistogramBins, 0.0);
  for (int c = k; c < kHistogramBins - k; ++c) {
    const double falling = neg_prefix[c + 1] - neg_prefix[c - k];
    const double rising = pos_prefix[c + k + 1] - pos_prefix[c];
    score[c] = std::min(falling, rising);
  }
  std::vector<Candidate> candidates;
  double best = 0;
  for (int c = k; c < kHistogramBins - k; ++c) {
    if (score[c] <= 0) continue;
    bool peak = true;
    for (int d = -k; d <= k && peak; ++d)
      if (d != 0 && (score[c + d] > score[c] || (d < 0 && score[c + d] == score[c]))) peak = false;
    if (!peak) continue;
    // The centre: midway between the mass centres of the two edges.
    double fn = 0, fw = 0, rn = 0, rw = 0;
    for (int i = c - k; i <= c; ++i) {
      fn += negative[i] * i;
      fw += negative[i];
    }
    for (int i = c; i <= c + k; ++i) {
      rn += positive[i] * i;
      rw += positive[i];
    }
    const double centre_bin = 0.5 * (fn / fw + rn / rw) + 0.5;
    const double r = centre_bin * kHistogramBin - kHistogramRange;
    if (prior) {
      if (std::abs(r - prior->left_ceiling_x_over_h) > kTrackingWindow &&
          std::abs(r - prior->right_ceiling_x_over_h) > kTrackingWindow)
        continue;
    }
    candidates.push_back({r, score[c]});
    best = std::max(best, score[c]);
  }
  std::erase_if(candidates, [&](const Candidate& c) { return c.score < 0.08 * best; });
  std::sort(candidates.begin(), candidates.end(), [](auto& a, auto& b) { return a.score > b.score; });
  if (candidates.size() > 10) candidates.resize(10);
  return candidates;
}

std::optional<RunnerLine> CeilingEstimator::refine_runner(const cv::Mat& gray, const Eigen::Matrix3d& R,
                                                          double r, int search_px) const {
  const LevelCamera& camera = camera_;
  const Eigen::Vector3d line = line_for_ceiling_x(R, r);
  // Walk the line in normalised coordinates, one pixel at a time, between the image borders.
  const Eigen::Vector2d direction(-line.y(), line.x());
  const Eigen::Vector2d origin = -line.z() * line.head<2>();  // closest point to the optical axis
  const double step = 1.0 / std::max(camera.lens().fx, camera.lens().fy);
  const double reach =
      1.5 * std::hypot(camera.lens().width / camera.lens().fx, camera.lens().height / camera.lens().fy);
  const double h = settings_.ceiling.ceiling_above_camera_m;
  std::vector<Eigen::Vector2d> points;
  std::vector<double> weights;
  int last_index = -1, in_view = 0;
  double darkness_sum = 0;
  const int limit = static_cast<int>(reach / step);
  // Profiles are read from the lightly blurred image: symmetric smoothing moves no centroid.
  const cv::Mat& image = blurred_;
  (void)gray;
  // Only the stretch inside the image is walked: find it with coarse 8-pixel steps first.
  int first = limit + 1, last = -limit - 1;
  for (int s = -limit; s <= limit; s += 8) {
    const Eigen::Vector2d p = camera.normalized_to_pixel(origin + (s * step) * direction);
    if (p.x() >= -8 && p.x() < camera.lens().width + 8 && p.y() >= -8 && p.y() < camera.lens().height + 8) {
      first = std::min(first, s - 8);
      last = std::max(last, s + 8);
    }
  }
  for (int s = std::max(first, -limit); s <= std::min(last, limit); ++s) {
    const Eigen::Vector2d q = origin + (s * step) * direction;
    const Eigen::Vector2d pixel = camera.normalized_to_pixel(q);
    const Eigen::Vector2d ahead = camera.normalized_to_pixel(q + step * direction);
    const Eigen::Vector2d tangent = ahead - pixel;
    const bool along_rows =
        std::abs(tangent.y()) >= std::abs(tangent.x());  // scan across: rows for steep lines
    const double scan_index = along_rows ? pixel.y() : pixel.x();
    const int index = static_cast<int>(round_to_nearest(scan_index));
    if (index == last_index) continue;
    const int extent = along_rows ? camera.lens().height : camera.lens().width;
    if (index < 0 || index >= extent) continue;
    last_index = index;
    // Where the line crosses this row (column).
    const double slope = along_rows ? tangent.x() / tangent.y() : tangent.y() / tangent.x();
    const double across = (along_rows ? pixel.x() : pixel.y()) + (index - scan_index) * slope;
    const int across_extent = along_rows ? camera.lens().width : camera.lens().height;
    // Expected width: runner width over the pixel footprint at this depth, widened by the slant of the scan.
    const Eigen::Vector3d w = R * Eigen::Vector3d(q.x(), q.y(), 1.0);
    if (w.z() <= 1e-6) continue;
    const double depth = h / w.z();  // along the ray, in units where the ray has z_c = 1
    const double width_px =
        settings_.ceiling.max_runner_width_m / depth * camera.lens().fx * std::sqrt(1 + slope * slope);
    const int half = std::clamp(static_cast<int>(std::ceil(0.5 * width_px + 3.0)), 3, 14);
    {
      const int c = static_cast<int>(round_to_nearest(across));
      if (c - half >= 0 && c + half < across_extent) ++in_view;  // a profile could be read here
    }
    // Pixels across the line: contiguous along a row, a stride apart along a column.
    const uchar* base = along_rows ? image.ptr<uchar>(index) : image.ptr<uchar>(0) + index;
    const std::ptrdiff_t stride = along_rows ? 1 : std::ptrdiff_t(image.step);
    double centre = across;
    if (search_px > 0) {
      // Tracking: the line is predicted, not found; start from the darkest pixel within the prediction's
      // uncertainty (the centroid passes below then refine it, and may not stray further than `half`).
      const int c = static_cast<int>(round_to_nearest(across));
      const int lo = std::max(half, c - search_px), hi = std::min(across_extent - 1 - half, c + search_px);
      int darkest = 256;
      for (int a = lo; a <= hi; ++a)
        if (base[a * stride] < darkest) {
          darkest = base[a * stride];
          centre = a;
        }
    }
    const double start = centre;
    double mass = 0, peak_darkness = 0, ridge_symmetry = 0;
    bool valid = false;
    int previous_c = INT_MIN;
    for (int pass = 0; pass < 3; ++pass) {
      const int c = static_cast<int>(round_to_nearest(centre));
      if (c == previous_c) break;  // the same window again gives the same centroid
      previous_c = c;
      const int lo = c - half, hi = c + half;
      if (lo < 0 || hi >= across_extent) break;
      const float left_bg = 0.5f * (base[lo * stride] + base[(lo + 1) * stride]),
                  right_bg = 0.5f * (base[hi * stride] + base[(hi - 1) * stride]);
      const float background_step = (right_bg - left_bg) / float(hi - lo);
      float background = left_bg + 2 * background_step;
      float sum = 0, moment = 0, darkest = 0, lowest = 255;
      for (int a = lo + 2; a <= hi - 2; ++a, background += background_step) {
        lowest = std::min(lowest, float(base[a * stride]));
        const float darkness = background - base[a * stride];
        if (darkness <= 0) continue;
        sum += darkness;
        moment += darkness * float(a);
        darkest = std::max(darkest, darkness);
      }
      if (sum <= 0 || darkest < contrast_floor_) break;
      const double next = double(moment) / sum;
      if (std::abs(next - start) > half) break;  // wandered off to another feature
      centre = next;
      mass = sum;
      peak_darkness = darkest;
      // Depth of the ridge below its darker side, as a fraction of the depth below its brighter side.
      ridge_symmetry =
          (std::min(left_bg, right_bg) - lowest) / std::max(1.0f, std::max(left_bg, right_bg) - lowest);
      valid = true;
    }
    if (!valid) continue;
    // A runner is thin: darkness spread much wider than expected is a sign, vent or shadow over it.
    if (mass / peak_darkness > width_px + 3.0) continue;
    // A runner is a dark ridge with tile on both sides (a light's glow may brighten one); the shaded strip of
    // a wall–ceiling edge has a darker wall on one side, little deeper than the strip, and is not.
    if (ridge_symmetry < 0.5) continue;
    darkness_sum += peak_darkness;
    const Eigen::Vector2d found_px =
        along_rows ? Eigen::Vector2d(centre, index) : Eigen::Vector2d(index, centre);
    points.push_back(camera.pixel_to_normalized(found_px));
    weights.push_back(std::sqrt(mass));
  }
  const int min_samples = std::max(12, camera.lens().height / 12);
  if (static_cast<int>(points.size()) < min_samples) return std::nullopt;
  const auto fit = fit_line_robust(points, weights, 0.25 / camera.lens().fx);
  if (!fit || fit->inliers < min_samples) return std::nullopt;
  RunnerLine runner;
  runner.line = normalized_line(fit->line);
  // The refined line must stay the one searched for (within 3°), not jump to a neighbour.
  if (std::abs(runner.line.head<2>().dot(line.head<2>())) < std::cos(3.0 * M_PI / 180.0)) return std::nullopt;
  runner.samples = fit->inliers;
  runner.rms_px = fit->rms * camera.lens().fx;
  runner.coverage = std::min(1.0, double(fit->inliers) / std::max(1, in_view));
  runner.darkness = darkness_sum / double(points.size());
  return runner;
}

PoseEstimate CeilingEstimator::search(const cv::Mat& gray, const Eigen::Vector2d& vp,
                                      const TrackingPrior* prior, std::vector<RunnerLine>* strongest,
                                      bool measure_roll) {
  PoseEstimate failure;
  const std::vector<Candidate> candidates = runner_candidates(vp, prior);
  const CameraAngles angles = camera_angles_from_vanishing_direction(Eigen::Vector3d(vp.x(), vp.y(), 1.0));
  const Eigen::Matrix3d R = camera_rotation_in_world(angles.yaw_rad, angles.elevation_rad);
  std::vector<std::optional<std::optional<RunnerLine>>> refined(candidates.size());
  auto refined_line = [&](size_t i) -> const std::optional<RunnerLine>& {
    if (!refined[i]) refined[i] = refine_runner(gray, R, candidates[i].ceiling_x_over_h);
    return *refined[i];
  };
  auto fail = [&](const std::string& why) {
    if (strongest)
      for (size_t i = 0; i < std::min<size_t>(candidates.size(), 3); ++i)
        if (const auto& line = refined_line(i)) strongest->push_back(*line);
    failure.error = why;
    return failure;
  };
  if (candidates.size() < 2) return fail("fewer than two runner lines found");
  // With no pair at the runner spacing, two continuous lines (the strongest candidates, refined) whose
  // spacing implies another ceiling are most likely the runners under a ceiling the config has wrong: say so,
  // rather than "one main runner in view" with both in view (30 realistic renders under 2.4 m against the
  // configured 2.006 m: 20 said so before; 25 now name 2.40–2.50 m, the other 5 "could not be followed").
  constexpr double kMinCoverage = 0.5;
  auto other_ceiling = [&]() -> std::optional<std::string> {
    std::vector<double> continuous;  // the candidates' ceiling X/h
    for (size_t i = 0; i < std::min<size_t>(candidates.size(), 6); ++i)
      if (const auto& line = refined_line(i); line && line->coverage >= kMinCoverage)
        continuous.push_back(candidates[i].ceiling_x_over_h);
    const double nominal = settings_.ceiling.ceiling_above_camera_m;
    double best_ceiling_m = 0;
    for (size_t i = 0; i < continuous.size(); ++i)
      for (size_t j = 0; j < continuous.size(); ++j) {
        const double separation = continuous[j] - continuous[i];
        if (separation <= 0) continue;
        const double ceiling_m = settings_.ceiling.runner_spacing_m / separation;
        if (best_ceiling_m == 0 ||
            std::abs(std::log(ceiling_m / nominal)) < std::abs(std::log(best_ceiling_m / nominal)))
          best_ceiling_m = ceiling_m;
      }
    // Far from the nominal, the pair is more likely a runner and a wall edge than the runners.
    if (best_ceiling_m == 0 || std::abs(std::log(best_ceiling_m / nominal)) > std::log(1.6))
      return std::nullopt;
    char why[240];
    std::snprintf(why, sizeof why,
                  "no runner pair at the configured spacing: the nearest pair of continuous lines implies a "
                  "ceiling about %.2f m above the camera, nominal %.2f m (scene.runner_spacing_m %.2f m)",
                  best_ceiling_m, nominal, settings_.ceiling.runner_spacing_m);
    return std::string(why);
  };
  // Pairs whose spacing gives a plausible ceiling distance, best supported first.
  struct Pair {
    size_t left, right;
    double score;
  };
  std::vector<Pair> pairs;
  const double spacing = settings_.ceiling.runner_spacing_m,
               nominal = settings_.ceiling.ceiling_above_camera_m;
  for (size_t i = 0; i < candidates.size(); ++i)
    for (size_t j = 0; j < candidates.size(); ++j) {
      const double separation = candidates[j].ceiling_x_over_h - candidates[i].ceiling_x_over_h;
      if (separation <= 0) continue;
      const double ratio = spacing / separation / nominal;
      if (std::abs(ratio - 1.0) > 1.25 * settings_.ceiling.ceiling_tolerance) continue;
      const double closeness = std::exp(-std::pow((ratio - 1.0) / 0.12, 2));
      pairs.push_back({i, j, std::min(candidates[i].score, candidates[j].score) * closeness});
    }
  if (pairs.empty())
    return fail(
        other_ceiling().value_or("no pair of lines matches the runner spacing at the nominal ceiling "
                                 "distance"));
  std::sort(pairs.begin(), pairs.end(), [](auto& a, auto& b) { return a.score > b.score; });
  failure.error = "runner lines could not be followed along the image";
  // Refine the leading pairs and keep the best supported pose: support (samples over residual), continuity,
  // ceiling distance and position (the camera between the walls, nearer the centreline). A door lintel, a
  // wall–ceiling edge or a tile seam can pair with a runner at nearly the right spacing; what tells them
  // apart is that a lintel or a panel edge is broken (coverage), and that a seam pair implies a ceiling the
  // cross tees contradict.
  struct Scored {
    PoseEstimate pose;
    double score, confidence;
    size_t left, right;  // candidate indices
  };
  std::vector<Scored> scored;
  static const std::string kBrokenPair =
      "a line of the best pair is broken (a door lintel or a panel edge, not a runner)";
  bool continuous_line = false;                      // some refined line is continuous enough to be a runner
  std::optional<std::optional<double>> tee_ceiling;  // measured once per search, when needed
  // Why no pair gave a pose: the best-ranked pair's reason among those of two continuous lines (runners, as
  // far as the image shows), else the broken pair's. (The last pair's reason had overwritten the rest, so a
  // broken pair tried last hid why a continuous one was refused.)
  enum class Reason { kNone, kBroken, kContinuous } reason = Reason::kNone;
  auto refuse = [&](Reason rank, const std::string& why) {
    if (rank <= reason) return;
    reason = rank;
    failure.error = why;
  };
  for (size_t p = 0; p < std::min<size_t>(pairs.size(), 6); ++p) {
    const auto& left = refined_line(pairs[p].left);
    const auto& right = refined_line(pairs[p].right);
    continuous_line |= (left && left->coverage >= kMinCoverage) || (right && right->coverage >= kMinCoverage);
    if (!left || !right) continue;
    if (std::min(left->coverage, right->coverage) < kMinCoverage) {
      refuse(Reason::kBroken, kBrokenPair);
      continue;
    }
    const Eigen::Vector3d vp_direction = left->line.cross(right->line);
    if (vp_direction.norm() < 1e-12) continue;
    PoseEstimate pose = pose_from_runner_lines(settings_, *left, *right, vp_direction);
    if (!pose.ok) {
      refuse(Reason::kContinuous, pose.error);
      continue;
    }
    if (std::abs(pose.elevation_rad - settings_.mount.elevation_rad) > settings_.elevation_search_rad ||
        std::abs(pose.camera_yaw_rad) > settings_.max_camera_yaw_rad) {
      refuse(Reason::kContinuous, "runner lines meet outside the expected vanishing-point region");
      continue;
    }
    const double ceiling_confidence = ceiling_support(pose, tee_ceiling);
    const double continuity = line_support(*left, *right);
    const double offset = pose.camera_lateral_m / spacing;
    const double support =
        std::min(left->samples, right->samples) / std::max(1.0, std::max(left->rms_px, right->rms_px) + 0.05);
    const double confidence = ceiling_confidence * continuity;
    scored.push_back(
        {pose, support * confidence * std::exp(-offset * offset), confidence, pairs[p].left, pairs[p].right});
  }
  if (scored.empty()) {
    if (continuous_line && failure.error == kBrokenPair)
      failure.error = other_ceiling().value_or("one main runner in view: no lateral position");
    return fail(failure.error);
  }
  std::sort(scored.begin(), scored.end(), [](auto& a, auto& b) { return a.score > b.score; });
  Scored& best = scored.front();
  // The main runners are the ceiling's most prominent lines: a continuous ridge well darker than both lines
  // of the pair (a runner beside two lighter tile seams that happen to lie one spacing apart) means the pair
  // is not the runners.
  const double pair_darkness = std::max(best.pose.left.darkness, best.pose.right.darkness);
  for (size_t i = 0; i < refined.size(); ++i) {
    if (i == best.left || i == best.right || !refined[i] || !*refined[i]) continue;
    const RunnerLine& other = **refined[i];
    if (other.coverage >= kMinCoverage && other.darkness > 1.5 * pair_darkness)
      return fail("a continuous line darker than the best pair: the pair is not the runners");
  }
  // A distinct pose nearly as well supported makes the answer ambiguous.
  for (size_t i = 1; i < scored.size(); ++i) {
    const PoseEstimate& other = scored[i].pose;
    if (std::abs(other.lateral_m - best.pose.lateral_m) < 0.05 &&
        std::abs(other.heading_rad - best.pose.heading_rad) < M_PI / 180.0)
      continue;
    // A distinct pose that is itself confident and has a fifth of the support or more: the image does not
    // say which is right (a tile-seam pair at nearly the runner spacing beside the runners).
    const double q = scored[i].score / best.score;
    if (scored[i].confidence >= settings_.min_confidence && q >= 0.2)
      return fail("ambiguous: two distinct runner pairs fit the spacing");
    best.confidence *= std::max(0.0, 1.0 - q * q);
    break;
  }
  best.pose.confidence = best.confidence;
  if (best.confidence < settings_.min_confidence) {
    char why[200];
    std::snprintf(why, sizeof why,
                  "low confidence %.2f (ceiling %.2f m against %.2f m %s, runner coverage %.0f %%)",
                  best.confidence, best.pose.ceiling_above_camera_m,
                  best.pose.tee_ceiling_m > 0 ? best.pose.tee_ceiling_m : nominal,
                  best.pose.tee_ceiling_m > 0 ? "from the cross tees" : "nominal",
                  100 * std::min(best.pose.left.coverage, best.pose.right.coverage));
    return fail(why);
  }
  // A roll the config does not know (mount.roll_deg) is a confident wrong pose: 0.47° of heading and 32 mm
  // per degree, every check above passed. The cross tees show it, where they are seen. A refusal for it
  // leaves `strongest` empty: the other vanishing points would find the same pair and the same tees.
  if (measure_roll && !prior) {
    constexpr double kDeg = 180.0 / M_PI;
    const RollAt at{best.pose.camera_yaw_rad, best.pose.elevation_rad, best.pose.ceiling_above_camera_m};
    const auto tees = tee_pattern(camera_rotation_in_world(at.yaw_rad, at.elevation_rad),
                                  best.pose.left.ceiling_x_over_h, best.pose.right.ceiling_x_over_h, &at);
    char why[320];
    if (tees && std::isfinite(tees->roll_offset_rad)) {
      best.pose.roll_offset_rad = failure.roll_offset_rad = tees->roll_offset_rad;
      if (std::abs(tees->roll_offset_rad) > settings_.max_roll_offset_rad) {
        std::snprintf(why, sizeof why,
                      "the cross tees show the camera rolled %+.2f° beyond mount.roll_deg (%.2f°), more than "
                      "%.2f°: set mount.roll_deg to about %.1f",
                      tees->roll_offset_rad * kDeg, settings_.mount.roll_rad * kDeg,
                      settings_.max_roll_offset_rad * kDeg,
                      (settings_.mount.roll_rad + tees->roll_offset_rad) * kDeg);
        failure.error = why;
        return failure;
      }
    } else if (settings_.ceiling.cross_tee_spacing_m > 0) {
      // Not measured is not checked: a frame that hides its tees must not pass where a clear one is refused.
      std::snprintf(
          why, sizeof why,
          "the mount's roll could not be checked: no clear cross tees %.2f m apart between the runners "
          "(scene.cross_tee_spacing_m; 0 for a ceiling without them leaves mount.roll_deg unchecked)",
          settings_.ceiling.cross_tee_spacing_m);
      failure.error = why;
      return failure;
    }
  }
  return best.pose;
}

double CeilingEstimator::ceiling_support(PoseEstimate& pose,
                                         std::optional<std::optional<double>>& tee_ceiling) const {
  // The ceiling distance the pair implies, against the cross tees' period when it strays from the nominal
  // one by more than 3 % (an independent metric of the same ceiling), else against the nominal (σ 8 %).
  const double nominal_error = pose.ceiling_above_camera_m / settings_.ceiling.ceiling_above_camera_m - 1.0;
  if (std::abs(nominal_error) <= 0.03) return std::exp(-std::pow(nominal_error / 0.08, 2));
  if (!tee_ceiling)
    tee_ceiling = tee_ceiling_distance(camera_rotation_in_world(pose.camera_yaw_rad, pose.elevation_rad),
                                       pose.left.ceiling_x_over_h, pose.right.ceiling_x_over_h);
  if (!*tee_ceiling) return std::exp(-std::pow(nominal_error / 0.08, 2));
  pose.tee_ceiling_m = **tee_ceiling;
  return std::exp(-std::pow((pose.ceiling_above_camera_m / pose.tee_ceiling_m - 1.0) / 0.05, 2));
}

std::optional<double> CeilingEstimator::tee_ceiling_distance(const Eigen::Matrix3d& R, double left_r,
                                                             double right_r) const {
  const std::optional<TeePattern> tees = tee_pattern(R, left_r, right_r, nullptr);
  if (!tees) return std::nullopt;
  return tees->ceiling_m;
}

std::optional<CeilingEstimator::TeePattern> CeilingEstimator::tee_pattern(const Eigen::Matrix3d& R,
                                                                          double left_r, double right_r,
                                                                          const RollAt* roll_at) const {
  const bool lean = roll_at != nullptr;
  const double period_m = settings_.ceiling.cross_tee_spacing_m;
  if (period_m <= 0 || right_r <= left_r) return std::nullopt;
  const LevelCamera& camera = camera_;
  const double nominal = settings_.ceiling.ceiling_above_camera_m;
  // Profiles along the runners (ceiling Y/h = t), just inside each runner: tiles and tees there, clear of
  // the light panels that sit between the runners. The first three are the left runner's, the last three the
  // right one's: a tee crosses both at the same t, unless the pose's rotation is wrong (the lean below).
  constexpr double kStep = 0.004;
  constexpr int kSteps = 2000;  // t from 0.2 to 8.2
  constexpr std::array<double, 6> kAcross{0.06, 0.1, 0.14, 0.86, 0.9, 0.94};
  std::vector<float> profile, left_profile, right_profile;
  profile.reserve(kSteps);
  if (lean) left_profile.reserve(kSteps), right_profile.reserve(kSteps);
  int run_start = 0, best_start = 0, best_length = 0;  // runs of `profile` indices
  int run_first_step = 0, best_first_step = 0;         // the step k of a run's first sample
  Eigen::Vector2d previous(NAN, NAN);
  const cv::Mat& image = blurred_;
  const CameraIntrinsics& lens = camera.lens();
  const bool distorted = lens.has_distortion();
  for (int k = 0; k < kSteps; ++k) {
    const double t = 0.2 + k * kStep;
    float sum = 0, left_sum = 0;
    int n = 0;
    bool far = false;
    for (size_t a = 0; a < kAcross.size(); ++a) {
      const double r = left_r + kAcross[a] * (right_r - left_r);
      const Eigen::Vector3d c = R.transpose() * Eigen::Vector3d(r, t, 1.0);
      if (c.z() <= 1e-6) break;  // a step is kept only with all six samples: the rest need not be read
      const Eigen::Vector2d q = camera.camera(c.head<2>() / c.z());
      const Eigen::Vector2d px = distorted ? lens.normalized_to_pixel(q) : lens.normalized_to_ideal_pixel(q);
      if (a == 0) {
        if (!std::isnan(previous.x()) && (px - previous).norm() < 0.12) far = true;  // under ~9 px a period
        previous = px;
      }
      if (px.x() < 0 || px.y() < 0 || px.x() > lens.width - 2 || px.y() > lens.height - 2) break;
      const int u = int(px.x()), v = int(px.y());
      const float fu = float(px.x() - u), fv = float(px.y() - v);
      const uchar* row0 = image.ptr<uchar>(v);
      const uchar* row1 = image.ptr<uchar>(v + 1);
      const float value =
          (1 - fv) * ((1 - fu) * row0[u] + fu * row0[u + 1]) + fv * ((1 - fu) * row1[u] + fu * row1[u + 1]);
      sum += value;
      if (a < 3) left_sum += value;
      ++n;
    }
    if (n == int(kAcross.size()) && !far) {
      if (int(profile.size()) == run_start) run_first_step = k;
      profile.push_back(sum / n);
      if (lean) left_profile.push_back(left_sum / 3), right_profile.push_back((sum - left_sum) / 3);
    } else {
      if (int(profile.size()) - run_start > best_length)
        best_start = run_start, best_length = int(profile.size()) - run_start,
        best_first_step = run_first_step;
      run_start = int(profile.size());
      if (far) break;
    }
  }
  if (int(profile.size()) - run_start > best_length)
    best_start = run_start, best_length = int(profile.size()) - run_start, best_first_step = run_first_step;
  // Periods of ceiling distances 0.7–1.35 × nominal.
  const int min_lag = int(std::floor(period_m / (1.35 * nominal) / kStep));
  const int max_lag = int(std::ceil(period_m / (0.7 * nominal) / kStep));
  const int n = best_length;
  if (min_lag < 2 || n < 3 * max_lag) return std::nullopt;
  // High-pass: less a moving average half the shortest period wide (shading, vignetting, the lights' glow);
  // a tee is a few steps wide.
  auto high_pass = [&](const std::vector<float>& in) {
    std::vector<double> cumulative(n + 1, 0.0), out(n);
    for (int i = 0; i < n; ++i)
      cumulative[i + 1] = cumulative[i] + in[best_start + i];
    for (int i = 0; i < n; ++i) {
      const int lo = std::max(0, i - min_lag / 4), hi = std::min(n, i + min_lag / 4 + 1);
      out[i] = in[best_start + i] - (cumulative[hi] - cumulative[lo]) / (hi - lo);
    }
    return out;
  };
  // Normalised correlation of a[i] with b[i + lag].
  auto correlation = [n](const std::vector<double>& a, const std::vector<double>& b, int lag) {
    double xy = 0, xx = 0, yy = 0;
    for (int i = std::max(0, -lag); i + std::max(0, lag) < n; ++i) {
      xy += a[i] * b[i + lag];
      xx += a[i] * a[i];
      yy += b[i + lag] * b[i + lag];
    }
    return xx > 0 && yy > 0 ? xy / std::sqrt(xx * yy) : 0.0;
  };
  const std::vector<double> x = high_pass(profile);
  // The period searched: the whole range, or for the roll (a pose at hand) within 10 % of its ceiling's.
  int search_lo = min_lag, search_hi = max_lag;
  if (lean && roll_at->ceiling_m > 0) {
    search_lo = std::max(min_lag, int(std::floor(period_m / (1.1 * roll_at->ceiling_m) / kStep)));
    search_hi = std::min(max_lag, int(std::ceil(period_m / (0.9 * roll_at->ceiling_m) / kStep)));
    if (search_hi - search_lo < 2) return std::nullopt;
  }
  std::vector<double> rho(max_lag + 2, 0.0);
  for (int lag = search_lo - 1; lag <= search_hi + 1; ++lag)
    rho[lag] = correlation(x, x, lag);
  int best = search_lo;
  for (int lag = search_lo; lag <= search_hi; ++lag)
    if (rho[lag] > rho[best]) best = lag;
  rho[best / 2] = correlation(x, x, best / 2);  // for the contrast below (best/2 < min_lag − 1)
  // A pulse train correlates with itself one period on and anti-correlates half a period on; noise and
  // lone features do neither.
  const double contrast = rho[best] - rho[best / 2];
  if (contrast < 0.25 || best == search_lo || best == search_hi) return std::nullopt;  // no clear period
  const double curvature = rho[best - 1] - 2 * rho[best] + rho[best + 1];
  const double shift = curvature < 0 ? 0.5 * (rho[best - 1] - rho[best + 1]) / curvature : 0.0;
  TeePattern tees;
  tees.ceiling_m = period_m / ((best + std::clamp(shift, -0.5, 0.5)) * kStep);
  if (lean) {
    // A roll the pose does not know shears its ceiling frame: a tee at ceiling Y/h = t on the left profiles
    // is at t·(1 + s) on the right ones, s = −cos(elevation)/cos(yaw)·Δr·roll to first order, Δr the
    // profiles' distance in X/h (derived from eq. 6.7 with a small φ; 0.881 per radian and unit Δr at the
    // rig's 27.9°, against 0.884 for cos e). Each tee's centre on either side, and the slope of their
    // differences over t through the origin, measure s and so the roll.
    const std::vector<double> left = high_pass(left_profile), right = high_pass(right_profile);
    // The tees: the summed profile's extremes of the strongest one's sign, at least a quarter of its depth
    // (the nearest tee is the largest), one a period at most.
    int strongest = 0;
    for (int i = 1; i < n; ++i)
      if (std::abs(x[i]) > std::abs(x[strongest])) strongest = i;
    const double polarity = x[strongest] < 0 ? -1.0 : 1.0, depth = std::abs(x[strongest]);
    std::vector<int> tee_at;
    for (int i = 1; i + 1 < n; ++i) {
      const double v = polarity * x[i];
      if (v < 0.25 * depth || v < polarity * x[i - 1] || v < polarity * x[i + 1]) continue;
      if (!tee_at.empty() && i - tee_at.back() < best / 2) {
        if (v > polarity * x[tee_at.back()]) tee_at.back() = i;
        continue;
      }
      tee_at.push_back(i);
    }
    const int reach = best / 4;
    // A side's tee centre: the centroid of its pulse, in a window started at the summed profile's extreme and
    // moved onto the centroid twice more (three passes), since that extreme lies between the two sides'
    // pulses.
    auto centre = [&](const std::vector<double>& profile_x, int at) {
      double c = at;
      for (int pass = 0; pass < 3; ++pass) {
        const int middle = int(std::lround(c));
        double sum = 0, moment = 0;
        for (int k = std::max(0, middle - reach); k <= std::min(n - 1, middle + reach); ++k) {
          const double w = std::max(0.0, polarity * profile_x[k]);
          sum += w;
          moment += w * k;
        }
        if (!(sum > 0)) return double(NAN);
        c = moment / sum;
      }
      return c;
    };
    std::vector<std::pair<double, double>> shifts;  // (t, Δt)
    for (int at : tee_at) {
      if (at < reach || at > n - 1 - reach) continue;  // a window cut by the run's end pulls the centres in
      const double cl = centre(left, at), cr = centre(right, at);
      if (!std::isfinite(cl) || !std::isfinite(cr)) continue;
      shifts.push_back({0.2 + (best_first_step + 0.5 * (cl + cr)) * kStep, (cr - cl) * kStep});
    }
    double st = 0, tt = 0;  // the least-squares shear through the origin: Δt = scale · t
    for (const auto& [t, tee_shift] : shifts) {
      st += tee_shift * t;
      tt += t * t;
    }
    if (shifts.size() >= 3 && tt > 0) {
      const double scale = st / tt;
      double residual = 0;
      for (const auto& [t, tee_shift] : shifts)
        residual += (tee_shift - scale * t) * (tee_shift - scale * t);
      // The tees agree with one shear to a tenth of a period: a shear, not a jumble of features.
      if (std::sqrt(residual / double(shifts.size())) < 0.1 * best * kStep) {
        const double across = (kAcross[4] - kAcross[1]) * (right_r - left_r);
        tees.roll_offset_rad =
            -scale * std::cos(roll_at->yaw_rad) / (std::cos(roll_at->elevation_rad) * across);
      }
    }
  }
  return tees;
}

PoseEstimate CeilingEstimator::track(const cv::Mat& gray, const TrackingPrior& prior) {
  PoseEstimate failure;
  failure.error = "tracking lost";
  const LevelCamera& camera = camera_;
  if (!tracking_ready_) return failure;  // the noise level comes from a full search first
  // No edge image and no vote: the runners are followed directly from where the prior puts them, then,
  // unless the prediction was close, once more from where they were found.
  cv::GaussianBlur(gray, blurred_, cv::Size(3, 3), 0.8);
  Eigen::Matrix3d R = camera_rotation_in_world(prior.camera_yaw_rad, prior.elevation_rad);
  double left_r = prior.left_ceiling_x_over_h, right_r = prior.right_ceiling_x_over_h;
  const int search_px = std::max(6, camera.lens().width / 24);
  PoseEstimate pose;
  for (int pass = 0; pass < 2; ++pass) {
    const auto left = refine_runner(gray, R, left_r, pass == 0 ? search_px : 0);
    const auto right = left ? refine_runner(gray, R, right_r, pass == 0 ? search_px : 0) : std::nullopt;
    if (!left || !right || std::min(left->coverage, right->coverage) < 0.5) return failure;
    const Eigen::Vector3d vp_direction = left->line.cross(right->line);
    if (vp_direction.norm() < 1e-12) return failure;
    pose = pose_from_runner_lines(settings_, *left, *right, vp_direction);
    if (!pose.ok) return failure;
    R = camera_rotation_in_world(pose.camera_yaw_rad, pose.elevation_rad);
    const double moved = std::max(std::abs(pose.left.ceiling_x_over_h - left_r),
                                  std::abs(pose.right.ceiling_x_over_h - right_r));
    const double turned = std::max(std::abs(pose.camera_yaw_rad - prior.camera_yaw_rad),
                                   std::abs(pose.elevation_rad - prior.elevation_rad));
    left_r = pose.left.ceiling_x_over_h;
    right_r = pose.right.ceiling_x_over_h;
    // The profiles are read across the predicted line; when the prediction was close (under ~2 px and
    // 0.5°) the centroids are the same from the found one, and the second pass is skipped.
    if (moved < 0.005 && turned < 0.5 * M_PI / 180.0) break;
  }
  // The same window as the tracked edge search: a runner that moved further than the odometry allows is not
  // the one predicted.
  if (std::abs(left_r - prior.left_ceiling_x_over_h) > kTrackingWindow ||
      std::abs(right_r - prior.right_ceiling_x_over_h) > kTrackingWindow ||
      std::abs(pose.elevation_rad - settings_.mount.elevation_rad) > settings_.elevation_search_rad ||
      std::abs(pose.camera_yaw_rad) > settings_.max_camera_yaw_rad)
    return failure;
  // Confidence as in the full search, without the ambiguity term (the prior resolves it).
  std::optional<std::optional<double>> tee_ceiling;
  const double ceiling_confidence = ceiling_support(pose, tee_ceiling);
  pose.confidence = ceiling_confidence * line_support(pose.left, pose.right);
  if (pose.confidence < settings_.min_confidence) return failure;
  pose.tracked = true;
  return pose;
}

PoseEstimate CeilingEstimator::estimate(const cv::Mat& gray, const TrackingPrior* prior, bool measure_roll) {
  PoseEstimate failure;
  const LevelCamera& camera = camera_;
  if (gray.empty() || gray.type() != CV_8UC1) {
    failure.error = "image is not 8-bit gray";
    return failure;
  }
  if (gray.cols != camera.lens().width || gray.rows != camera.lens().height) {
    failure.error = "image is " + std::to_string(gray.cols) + "x" + std::to_string(gray.rows) +
                    " but the camera is configured for " + std::to_string(camera.lens().width) + "x" +
                    std::to_string(camera.lens().height);
    return failure;
  }
  if (prior) {
    PoseEstimate pose = track(gray, *prior);
    if (pose.ok) return pose;
  }
  if (!extract_edges(gray, failure.error)) return failure;
  if (prior) {
    const Eigen::Vector2d predicted = runner_vanishing_point(prior->camera_yaw_rad, prior->elevation_rad);
    PoseEstimate pose = search(gray, refine_vanishing_point(predicted, 2.0 * M_PI / 180.0), prior);
    if (pose.ok) {
      pose.tracked = true;
      return pose;
    }
  }
  const auto voted = vote_vanishing_point();
  if (!voted) {
    failure.error = "no vanishing point: no family of lines converges below the image";
    return failure;
  }
  std::vector<RunnerLine> strongest;
  PoseEstimate pose =
      search(gray, refine_vanishing_point(*voted, 2.0 * M_PI / 180.0), nullptr, &strongest, measure_roll);
  // Second chance: when the lines that carry the vote all lie on one side (a wall, its edge and a door
  // lintel beside one runner) the point slides along them and the far runner is missed. A refined runner is
  // accurate and the vanishing point lies on it: restart from its crossing with the nominal elevation's row
  // (eq. 6.21), for each of the strongest lines in turn.
  const double row = std::tan(settings_.mount.elevation_rad);
  for (const RunnerLine& line : strongest) {
    if (pose.ok) break;
    const Eigen::Vector3d& l = line.line;
    if (std::abs(l.x()) < 1e-9) continue;
    PoseEstimate retry =
        search(gray, Eigen::Vector2d(-(l.y() * row + l.z()) / l.x(), row), nullptr, nullptr, measure_roll);
    if (retry.ok) pose = retry;
  }
  return pose;
}

}  // namespace aumer::vision
