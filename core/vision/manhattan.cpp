// Manhattan-frame estimation; see manhattan.h.
#include "core/vision/manhattan.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <opencv2/ximgproc.hpp>
#include <random>

namespace aumer::vision {
namespace {

struct GreatCircle {
  Eigen::Vector3d normal;  // unit normal of the plane through the camera centre and the segment
  Eigen::Vector3d mid;     // unit direction of the segment midpoint
  double weight;           // segment length, px
  double half_angle;       // angular half-length of the segment, for the consistency test
};

// Angle between the segment's great circle and the great circle through its midpoint and the vanishing
// direction: the usual segment–VP consistency measure, small when the segment points at the VP.
double consistency(const GreatCircle& c, const Eigen::Vector3d& vp) {
  const Eigen::Vector3d n2 = c.mid.cross(vp);
  const double norm = n2.norm();
  if (norm < 1e-9) return 0.0;
  return std::acos(std::min(1.0, std::abs(c.normal.dot(n2 / norm))));
}

Eigen::Matrix3d nearest_rotation(const Eigen::Matrix3d& m) {
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(m, Eigen::ComputeFullU | Eigen::ComputeFullV);
  return svd.matrixU() * svd.matrixV().transpose();
}

}  // namespace

std::vector<LineSegment> detect_line_segments(const cv::Mat& gray, double min_length_px) {
  const auto detector =
      cv::ximgproc::createFastLineDetector(static_cast<int>(min_length_px), 1.414f, 50.0, 50.0, 3, true);
  std::vector<cv::Vec4f> raw;
  detector->detect(gray, raw);
  std::vector<LineSegment> segments;
  segments.reserve(raw.size());
  for (const auto& s : raw)
    segments.push_back({{s[0], s[1]}, {s[2], s[3]}});
  return segments;
}

ManhattanFrame estimate_manhattan_frame(const std::vector<LineSegment>& segments,
                                        const CameraIntrinsics& camera, const ManhattanSettings& settings) {
  ManhattanFrame frame;
  std::vector<GreatCircle> circles;
  const double min_length =
      settings.min_length_px > 0 ? settings.min_length_px : 0.025 * std::hypot(camera.width, camera.height);
  for (const LineSegment& s : segments) {
    const double length = (s.b_px - s.a_px).norm();
    if (length < min_length) continue;
    const Eigen::Vector2d a = camera.pixel_to_normalized(s.a_px), b = camera.pixel_to_normalized(s.b_px);
    const Eigen::Vector3d pa = Eigen::Vector3d(a.x(), a.y(), 1.0).normalized();
    const Eigen::Vector3d pb = Eigen::Vector3d(b.x(), b.y(), 1.0).normalized();
    const Eigen::Vector3d n = pa.cross(pb);
    if (n.norm() < 1e-12) continue;
    circles.push_back(
        {n.normalized(), (pa + pb).normalized(), length, 0.5 * std::acos(std::min(1.0, pa.dot(pb)))});
  }
  if (circles.size() < 6) {
    frame.error = "too few line segments for vanishing points";
    return frame;
  }
  // Sampling favours long segments.
  std::vector<double> cumulative(circles.size());
  double total = 0;
  for (size_t i = 0; i < circles.size(); ++i)
    cumulative[i] = (total += circles[i].weight);
  std::mt19937 rng(settings.seed);
  std::uniform_real_distribution<double> pick(0.0, total);
  auto sample = [&] {
    return static_cast<size_t>(std::lower_bound(cumulative.begin(), cumulative.end(), pick(rng)) -
                               cumulative.begin());
  };
  const double tol = settings.inlier_angle_rad;
  auto score_of = [&](const Eigen::Matrix3d& axes) {
    double score = 0;
    for (const GreatCircle& c : circles) {
      double best = tol;
      for (int k = 0; k < 3; ++k)
        best = std::min(best, consistency(c, axes.col(k)));
      score += c.weight * (1.0 - best / tol);  // truncated linear kernel
    }
    return score;
  };
  Eigen::Matrix3d best_axes = Eigen::Matrix3d::Identity();
  double best_score = -1;
  for (int h = 0; h < settings.hypotheses; ++h) {
    const size_t i = sample(), j = sample(), k = sample();
    if (i == j || j == k || i == k) continue;
    Eigen::Vector3d v1 = circles[i].normal.cross(circles[j].normal);
    if (v1.norm() < 1e-6) continue;
    v1.normalize();
    Eigen::Vector3d v2 = v1.cross(circles[k].normal);  // on segment k's circle and orthogonal to v1
    if (v2.norm() < 1e-6) continue;
    v2.normalize();
    Eigen::Matrix3d axes;
    axes << v1, v2, v1.cross(v2);
    const double score = score_of(axes);
    if (score > best_score) {
      best_score = score;
      best_axes = axes;
    }
  }
  if (best_score <= 0) {
    frame.error = "no consistent vanishing points";
    return frame;
  }
  // Refinement: each direction the least-squares point of its inlier circles, then the nearest rotation.
  std::vector<int> support(3, 0);
  for (int iteration = 0; iteration < 5; ++iteration) {
    Eigen::Matrix3d refined = best_axes;
    std::fill(support.begin(), support.end(), 0);
    std::array<Eigen::Matrix3d, 3> scatter;
    for (auto& s : scatter)
      s.setZero();
    for (const GreatCircle& c : circles) {
      int owner = -1;
      double best = tol;
      for (int k = 0; k < 3; ++k) {
        const double a = consistency(c, best_axes.col(k));
        if (a < best) {
          best = a;
          owner = k;
        }
      }
      if (owner < 0) continue;
      scatter[owner] += c.weight * c.normal * c.normal.transpose();
      ++support[owner];
    }
    for (int k = 0; k < 3; ++k) {
      if (support[k] < 2) continue;
      const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(scatter[k]);
      Eigen::Vector3d v = solver.eigenvectors().col(0);
      if (v.dot(best_axes.col(k)) < 0) v = -v;
      refined.col(k) = v;
    }
    // Weight the orthogonalisation by support: keep well-supported directions, adjust weak ones.
    Eigen::Matrix3d weighted = refined;
    for (int k = 0; k < 3; ++k)
      weighted.col(k) *= std::sqrt(1.0 + support[k]);
    best_axes = nearest_rotation(weighted);
  }
  frame.ok = true;
  for (int k = 0; k < 3; ++k) {
    frame.directions.push_back(best_axes.col(k));
    frame.support.push_back(support[k]);
  }
  // Vertical: the direction closest to the image's y axis.
  frame.vertical = 0;
  for (int k = 1; k < 3; ++k)
    if (std::abs(best_axes(1, k)) > std::abs(best_axes(1, frame.vertical))) frame.vertical = k;
  // Horizon: the image of the plane orthogonal to the vertical, l = K⁻ᵀ·v.
  const Eigen::Vector3d v = best_axes.col(frame.vertical);
  Eigen::Vector3d l(v.x() / camera.fx, v.y() / camera.fy,
                    v.z() - v.x() * camera.cx / camera.fx - v.y() * camera.cy / camera.fy);
  l /= l.head<2>().norm();
  if (l.y() < 0) l = -l;
  frame.horizon = l;
  return frame;
}

}  // namespace aumer::vision
