// Manhattan-frame estimation; see manhattan.h.
#include "core/vision/manhattan.h"

#include <Eigen/Dense>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <opencv2/imgproc.hpp>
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
// Returned as the sine of that angle, which orders the same for the small angles that matter.
double consistency(const GreatCircle& c, const Eigen::Vector3d& vp) {
  const Eigen::Vector3d n2 = c.mid.cross(vp);
  const double norm_sq = n2.squaredNorm();
  if (norm_sq < 1e-18) return 0.0;
  // |n × n2| / |n2| = sin(angle between the two great circles' normals)
  return c.normal.cross(n2).norm() / std::sqrt(norm_sq);
}

// The direction (column of `axes`) a segment is consistent with, or −1 when none is within `tol`.
int owning_direction(const GreatCircle& c, const Eigen::Matrix3d& axes, double tol) {
  int owner = -1;
  double best = tol;
  for (int k = 0; k < 3; ++k) {
    const double a = consistency(c, axes.col(k));
    if (a < best) {
      best = a;
      owner = k;
    }
  }
  return owner;
}

Eigen::Matrix3d nearest_rotation(const Eigen::Matrix3d& m) {
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(m, Eigen::ComputeFullU | Eigen::ComputeFullV);
  return svd.matrixU() * svd.matrixV().transpose();
}

}  // namespace

// Greedy merge of collinear fragments of one edge (LSD breaks long building edges at occlusions, texture and
// gradient-orientation noise): two segments merge when their directions differ by < 0.5°, each one's
// endpoints lie within 2 px of the other's line, and they overlap or leave a gap < 20 px along it. The merged
// segment lies on the length-weighted mean line of the two, between their extreme projections. Repeated
// until nothing merges. Why it helps: a joined edge's great circle is fitted over its whole length (a
// fragment's normal is only as good as its short baseline), and pieces shorter than the length threshold
// count again; counting fragments once without joining them did not help (93.2–93.7, below). YUD-train
// (tools/eval-vp): 94.12 % AUC (93.72 without; seeds 94.11–94.15), 29 images better and 19 worse, bootstrap
// 95 % interval of the gain +0.02…+0.82. But these thresholds were chosen on this split: over 27 settings
// (1.5/2/3 px, gaps 10/20/30 px, 0.3/0.5/1°) the AUC runs 93.31–94.13 (23 beat no merging; 0.5° best in
// every cell), and chosen leave-one-series-out (on three of P1020, P1030, P1040, P1080, scored on the
// fourth) it pools to 93.76, a gain of +0.04 (interval −0.33…+0.42). Expect +0 to +0.3 on unseen images.
// Costs 5–35 ms an image at 640 × 480.
std::vector<LineSegment> merge_collinear_segments(std::vector<LineSegment> segments) {
  constexpr double kMaxDistancePx = 2.0, kMaxGapPx = 20.0;
  const double cos_max_angle = std::cos(0.5 * M_PI / 180.0);
  for (bool changed = true; changed;) {
    changed = false;
    std::sort(segments.begin(), segments.end(), [](const LineSegment& a, const LineSegment& b) {
      return (a.b_px - a.a_px).squaredNorm() > (b.b_px - b.a_px).squaredNorm();
    });
    std::vector<char> merged(segments.size(), 0);
    for (size_t i = 0; i < segments.size(); ++i) {
      if (merged[i]) continue;
      for (size_t j = i + 1; j < segments.size(); ++j) {
        if (merged[j]) continue;
        LineSegment& a = segments[i];
        const LineSegment& b = segments[j];
        const double la = (a.b_px - a.a_px).norm(), lb = (b.b_px - b.a_px).norm();
        if (la < 1e-9 || lb < 1e-9) continue;
        const Eigen::Vector2d ua = (a.b_px - a.a_px) / la, ub = (b.b_px - b.a_px) / lb;
        if (std::abs(ua.dot(ub)) < cos_max_angle) continue;
        const Eigen::Vector2d na(-ua.y(), ua.x()), nb(-ub.y(), ub.x());
        if (std::abs(na.dot(b.a_px - a.a_px)) > kMaxDistancePx ||
            std::abs(na.dot(b.b_px - a.a_px)) > kMaxDistancePx ||
            std::abs(nb.dot(a.a_px - b.a_px)) > kMaxDistancePx ||
            std::abs(nb.dot(a.b_px - b.a_px)) > kMaxDistancePx)
          continue;
        const double t0 = ua.dot(b.a_px - a.a_px), t1 = ua.dot(b.b_px - a.a_px);
        const double gap = std::max(std::min(t0, t1) - la, -std::max(t0, t1));  // > 0: a gap, else overlap
        if (gap > kMaxGapPx) continue;
        const Eigen::Vector2d points[4] = {a.a_px, a.b_px, b.a_px, b.b_px};
        const Eigen::Vector2d centre = (la * (a.a_px + a.b_px) + lb * (b.a_px + b.b_px)) / (2 * (la + lb));
        const Eigen::Vector2d direction = (la * ua + (ua.dot(ub) >= 0 ? lb : -lb) * ub).normalized();
        double t_min = 0, t_max = 0;
        for (int k = 0; k < 4; ++k) {
          const double t = direction.dot(points[k] - centre);
          t_min = k == 0 ? t : std::min(t_min, t);
          t_max = k == 0 ? t : std::max(t_max, t);
        }
        a.a_px = centre + t_min * direction;
        a.b_px = centre + t_max * direction;
        merged[j] = 1;
        changed = true;
      }
    }
    std::vector<LineSegment> kept;
    kept.reserve(segments.size());
    for (size_t i = 0; i < segments.size(); ++i)
      if (!merged[i]) kept.push_back(segments[i]);
    segments.swap(kept);
  }
  return segments;
}

std::vector<LineSegment> detect_line_segments(const cv::Mat& gray, double min_length_px) {
  // LSD (Grompone von Gioi et al.): sub-pixel segments with an a-contrario false-detection control, then
  // collinear fragments merged (before the length threshold, so fragments of a long edge count).
  const cv::Ptr<cv::LineSegmentDetector> detector = cv::createLineSegmentDetector(cv::LSD_REFINE_STD);
  std::vector<cv::Vec4f> raw;
  detector->detect(gray, raw);
  std::vector<LineSegment> all;
  all.reserve(raw.size());
  for (const auto& s : raw)
    all.push_back(LineSegment{{s[0], s[1]}, {s[2], s[3]}});
  std::vector<LineSegment> segments;
  for (const LineSegment& segment : merge_collinear_segments(std::move(all)))
    if ((segment.b_px - segment.a_px).norm() >= min_length_px) segments.push_back(segment);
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
  // The longest segments carry the structure; a few hundred of them bound the cost of every hypothesis.
  constexpr size_t kMaxCircles = 400;
  if (circles.size() > kMaxCircles) {
    std::nth_element(circles.begin(), circles.begin() + kMaxCircles, circles.end(),
                     [](const GreatCircle& a, const GreatCircle& b) { return a.weight > b.weight; });
    circles.resize(kMaxCircles);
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
  const double tol = std::sin(settings.inlier_angle_rad);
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
  // Refinement of all three directions at once, kept exactly orthogonal: Gauss–Newton on the rotation
  // whose columns they are, minimising Σ w·(n_i · r_k(i))² (each segment's great circle should contain its
  // vanishing direction), with Cauchy weights and re-assignment of segments every iteration. Every segment
  // counts once, whatever its length: long segments are already favoured by the sampling and the score, and
  // weighting their residuals by length as well lets a few long edges (the ones a lens or an imperfect
  // facade bends most) outweigh the many short ones. YUD-train, free-vertical horizon below with its fit
  // weighted by length^p: p = 0, 1, 2, 3 gave 93.6, 93.4, 92.8, 91.8 % AUC (a monotone trend, not a tuned
  // optimum); unweighting this refinement as well adds 0.1.
  std::vector<int> support(3, 0);
  Eigen::Matrix3d axes = best_axes;
  const double scale = std::sin(1.0 * M_PI / 180.0);
  for (int iteration = 0; iteration < 8; ++iteration) {
    Eigen::Matrix3d JtJ = Eigen::Matrix3d::Zero();
    Eigen::Vector3d Jtr = Eigen::Vector3d::Zero();
    std::fill(support.begin(), support.end(), 0);
    for (const GreatCircle& c : circles) {
      const int owner = owning_direction(c, axes, tol);
      if (owner < 0) continue;
      ++support[owner];
      const Eigen::Vector3d r_k = axes.col(owner);
      const double residual = c.normal.dot(r_k);
      // r_k + δ × r_k: d(n·r_k)/dδ = r_k × n
      const Eigen::Vector3d jacobian = r_k.cross(c.normal);
      const double w = 1.0 / (1.0 + std::pow(residual / scale, 2));
      JtJ += w * jacobian * jacobian.transpose();
      Jtr += w * jacobian * residual;
    }
    if (JtJ.determinant() < 1e-18) break;
    const Eigen::Vector3d delta = -JtJ.ldlt().solve(Jtr);
    const double angle = delta.norm();
    if (angle > 0) axes = Eigen::AngleAxisd(angle, delta / angle).toRotationMatrix() * axes;
    if (angle < 1e-7) break;
  }
  best_axes = nearest_rotation(axes);
  // RANSAC always returns its best frame, so curves give one too: one circle's 54 LSD pieces gave three
  // "directions" explaining 4, 2 and 4 of them, and a horizon 20° off level, ok (researcher tryout). A
  // Manhattan scene's lines mostly point at its three vanishing points: on YUD-train the directions
  // explain 55 % or more of the segments, and the second best supported one has 24 segments or more
  // (circles and ellipses: 12–19 %, at most 8). Lines of random orientation would meet any three points
  // within the inlier angle about 7 % of the time (3 × 2 × 2°/180°).
  {
    std::vector<int> by_support = support;
    std::sort(by_support.begin(), by_support.end());
    const int explained = by_support[0] + by_support[1] + by_support[2];
    constexpr double kMinExplained = 0.3;
    constexpr int kMinSecondSupport = 10;
    if (explained < kMinExplained * circles.size() || by_support[1] < kMinSecondSupport) {
      // Which test failed is said (a CLI audit: "explain 6 of 6 segments" read as a pass).
      char text[240];
      if (explained < kMinExplained * circles.size())
        std::snprintf(text, sizeof text,
                      "no Manhattan structure: the best three directions explain %d of %zu segments (%d, %d, "
                      "%d), under %.0f %%",
                      explained, circles.size(), support[0], support[1], support[2], 100 * kMinExplained);
      else
        std::snprintf(text, sizeof text,
                      "no Manhattan structure: the second best supported direction has %d segments, under %d "
                      "(the best three: %d, %d, %d of %zu)",
                      by_support[1], kMinSecondSupport, support[0], support[1], support[2], circles.size());
      frame.error = text;
      return frame;
    }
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
  // Horizon: l = K⁻ᵀ·v for the vertical direction v refitted on its own inliers without the orthogonality
  // constraint (which real intrinsics only approximate). For an orthogonal frame this is the line through the
  // two horizontal vanishing points (the YUD ground truth's definition), but the horizontal groups are the
  // weaker evidence: a segment lying along the horizon is consistent with both horizontal points, so the two
  // groups mix. Measured on YUD-train (tools/eval-vp): this horizon 93.7 % AUC (93.4 % with length-weighted
  // fits), the orthogonal frame's vertical 92 %, the line through the two refitted horizontal points 91 %.
  // Also tried, all at 91–92 %: a horizon-constrained fit (zenith free, both horizontal points free on its
  // horizon: 4 parameters); a grid search of the zenith scored by its vertical support plus the two strongest
  // modes of the other segments' intersections with the candidate horizon, after Simon, Fond, Berger
  // (ECCV 2018, "A-contrario horizon-first vanishing point detection using second-order grouping laws");
  // an iteratively re-weighted refit of this free vertical. LSD variants (no or advanced refinement, other
  // scales, finer gradient quantisation) and no cap on the number of segments moved the AUC by < 0.3.
  // Other detectors, each alone and with LSD: OpenCV's FastLineDetector 91.1–92.4 (with LSD 92.9), EDLines
  // 91.6–93.5; LSD at two scales 92.9–93.7; endpoints refitted to sub-pixel gradient peaks 92.9–93.3.
  // Only merging LSD's collinear fragments (detect_line_segments) helps: 94.1 (+0.04 held out, see there).
  // With merging on, re-tested: the vertical's refit weighted by length^0.5 or ^1 (94.0, 93.8), the
  // orthogonal frame's vertical (92.0), the line through the free horizontal points (91.5) or its average
  // with this horizon (93.6), inlier angles of 1.5° and 2.5° (94.05–94.2, 93.5), minimum lengths of 2 % and
  // 3.5 % of the diagonal (93.5, 92.6): none better beyond the seeds' ±0.05.
  // Later, none above 93.81 (a scratch harness scoring as tools/eval-vp does; RANSAC seeds move it ±0.05):
  // this horizon fused with the horizontal points' by their Fisher (92.3) or bootstrap (92.5) covariances;
  // the horizontal points by a 1-D search on this horizon, then fused (93.6–93.8); a per-image focal length
  // from the three free points, ±15 % (92.9); segments tested by their endpoints' distance in pixels
  // (89–92.8); a Taubin fit of the vertical (93.79); the best of the top 5 or 20 refined hypotheses (93.7);
  // inlier angles of 0.5–3° (92.9–93.7); the horizontal points refitted on the segments above this horizon
  // only (facades, not kerbs and road markings: 91.4), or averaged with it (93.5); fragments of one edge
  // (great circles within 0.1–1° of each other) counted once in this refit (93.7–93.2). Other intrinsics
  // would be fitting this split and are not enough: a focal length of 650, 665, 685 px for the dataset's
  // 674.9 gives 93.9, 94.1, 92.9 (the EXIF focal length is the same 5.8 mm in every image), a radial
  // k1 of −0.02 or +0.02 (93.9, 93.1); P1080's offset grows with the camera's upward tilt (0.062 px per px
  // of true horizon below the centre, ≈0 in P1020 and P1040), which no one camera for all removes. No
  // convention error either: shifting every horizon by a constant −4…+4 px gives at most 93.9, as the biases
  // differ by sequence (P1080 +8.1 px, P1030 +28, P1040 −1.4, P1020 +0.7). Why it stops there: the ground
  // truth's frame is not the best fit to these segments. Scored by the consensus above, the refined frame
  // beats the ground truth's in 50 of the 51 images at 2° and in 44–49 at 0.25–1°, so no consensus or refit
  // on LSD segments converges to it; the labelled truth was fitted to hand-picked lines (it leaves out kerbs
  // and roads; P1080's horizon sits 8 px above ours on average, all three of our directions agreeing with one
  // another). And measured the other way (a scratch program on this file's segments): assigned at 2° to the
  // ground truth's own directions and fitted once, the free vertical's horizon scores 94.2, the line through
  // the two free horizontal points 95.7, the orthogonal frame 96.1; re-assigned and refitted until they
  // settle (10 rounds), 93.4, 93.2 and 94.0, and from this RANSAC's frame 93.4, 92.8 and 93.9. The truth is
  // one step from these segments' fixed point, not at it. Edge pixels instead of segments (the evidence of
  // Denis, Elder, Estrada, ECCV 2008, whose dataset this is): Canny pixels of a σ = 1 px blur, EM on three
  // orthogonal directions plus an outlier class (σ 2°, half outliers), weighted by gradient magnitude, the
  // free vertical refitted on them, starting from this frame: 94.15 % with 3 × 3 Sobel orientations (30 of 51
  // images better; bootstrap 95 % interval of the gain over images −0.9…+1.7), but 92.9 % with Scharr's
  // more isotropic ones, and on a synthetic photograph of known directions (150 anti-aliased strokes) the
  // Sobel version settles 0.2–0.6° from the truth where Scharr's is within 0.15°. Its gain on this split
  // comes from the operator's orientation bias, not from better evidence: not merged. Atlanta world (a
  // scratch harness reproducing 93.72): further horizontal points by sequential RANSAC on the segments no
  // direction owns, within 5° of this horizon, the vertical refitted jointly on its segments and v·h = 0 for
  // each point (robust weights by count, √count or Fisher information, 10 or 20 segments at least, with or
  // without the two Manhattan points): 85.1–93.84, the best changing 12 images, 6 better and 6 worse
  // (bootstrap gain −0.20…+0.48). Those extra points lie a median 3–4° off the true horizon (this free
  // vertical's 0.45°): mostly tails of the Manhattan groups and sloped structure, not other building
  // directions. Stop 35 (a scratch harness on this file's segments, reproducing 94.13): the worst images'
  // errors are the ground truth's, not a choice between our evidences. In P1030004 and P1080018 (0.072 and
  // 0.051) the horizon from this free vertical and the line through the two free horizontal points agree
  // (+33.3 and +33.9 px, +24.1 and +24.1 px below the truth), while one of the truth's horizontal points is a
  // median 3.4–3.9° off the long segments (> 60 px) we give it (ours 0.4–0.55°). An orthogonal refit with the
  // vertical group's weight λ times the others' rises monotonically to this horizon (λ = 1, 3, 10, 30, 1000:
  // 92.0, 92.8, 93.5, 94.0, 94.2); a focal length per image scored by the frame's support (600–750 px) shows
  // no sequence's own (P1080: 650–750), so no camera explains the tilt-dependent offset either. And the
  // segments agree with the dataset's camera: the orthocentre of the three free points (the principal point,
  // for square pixels) has a median of (308, 248) px and the focal length 679 px over the 39 images with
  // three finite points (given: (307.6, 251.5), 674.9), P1080018 alone (316, 252), 672. In these images the
  // truth is an orthogonal frame pitched about 2° from the segments' (P1080018: vertical point at v = −4448
  // against −3511, both horizontal points 24 px higher), which no fit to these segments, with this camera,
  // reaches. Stop 37 (a scratch harness reproducing 94.12; horizons: this free vertical / the line through
  // the free horizontal points / the orthogonal frame's): segments ambiguous between two directions (a
  // best-to-second margin of 0.1–2°, or within 2–4° of two) left out of the refinement, the free refits or
  // both; one fixed assignment from RANSAC's frame (0.5–2°), 1–4 rounds instead of 8, hysteresis (a segment
  // keeps its direction to 2° + 0.25–2°), soft responsibilities (σ 0.5–2°), an inlier angle annealed from
  // 3° to 0.5°: 92.3–94.19, none beyond the seeds' 94.12–94.17, chosen leave-one-series-out at most 94.17.
  // Started from the truth's own frame with its 2° assignment held fixed, the orthogonal fit's horizon falls
  // from 96.5 (one step) to 95.0 (converged): the high scores come from knowing the truth, not the procedure.
  std::array<Eigen::Vector3d, 3> free_axes;
  for (int k = 0; k < 3; ++k) {
    Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
    int count = 0;
    for (const GreatCircle& c : circles) {
      const int owner = owning_direction(c, best_axes, tol);
      if (owner != k) continue;
      scatter += c.normal * c.normal.transpose();  // one observation per segment, as in the refinement
      ++count;
    }
    free_axes[k] = best_axes.col(k);
    if (count >= 3) {
      const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(scatter);
      const Eigen::Vector3d v = solver.eigenvectors().col(0);
      if (std::abs(v.dot(best_axes.col(k))) > std::cos(5.0 * M_PI / 180.0)) free_axes[k] = v;
    }
  }
  const Eigen::Vector3d v = free_axes[frame.vertical];  // l = K⁻ᵀ·v
  Eigen::Vector3d l(v.x() / camera.fx, v.y() / camera.fy,
                    v.z() - v.x() * camera.cx / camera.fx - v.y() * camera.cy / camera.fy);
  l /= l.head<2>().norm();
  if (l.y() < 0) l = -l;
  frame.horizon = l;
  return frame;
}

}  // namespace aumer::vision
