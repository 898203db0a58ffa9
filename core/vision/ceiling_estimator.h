// Vision pose estimator (thesis §6.5): main runner lines → dominant vanishing point → camera yaw and
// elevation (eqs. 6.24–6.25) → lateral position from the two runners of known spacing (§6.5.3) → vehicle pose
// with the camera mount applied (eqs. 6.51–6.68). Two methods: the team's default and the thesis as
// published.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <cstdint>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "core/vision/camera_model.h"

namespace aumer::vision {

// What the estimator knows of the ceiling (CONVENTIONS.md `scene:`).
struct CeilingModel {
  double runner_spacing_m = 0.91;
  double ceiling_above_camera_m =
      2.006;                         // nominal: a plausibility check; the estimate comes from the spacing
  double ceiling_tolerance = 0.15;   // accepted relative deviation of the measured ceiling distance
  double max_runner_width_m = 0.04;  // T-bar runners are 12–30 mm wide
  // Cross tees every … along the runners (2 ft in the thesis' ceiling; 0.6 m in metric grids): where they
  // are visible their period measures the ceiling distance independently of the runner pair. 0: none.
  double cross_tee_spacing_m = 0.61;
};

struct EstimatorSettings {
  CameraIntrinsics camera;
  CameraMount mount;
  CeilingModel ceiling;
  double elevation_search_rad = 0.1745;  // ± around the mount's nominal elevation
  double max_camera_yaw_rad = 0.70;      // ±40°: beyond ~±20° the runners leave the view (§7.4)
  double lookahead_m = 1.2;              // distance of the hypothetical points ahead of the camera (§6.5.3)
  // The thesis method's plausibility step: the measured tilt scattered by 0.88° about 62.1° (§7.4, Fig. 7.8);
  // three of those is as far as a real vanishing point of the rigid mount strays.
  double thesis_elevation_tolerance_rad = 3 * 0.88 * M_PI / 180.0;
  // The thesis method's runner-pair step (after the listing, which has none): the line the listing takes the
  // lateral position from, B(1), must have a partner among the steep lines one runner spacing away at the
  // known ceiling distance, or there is no pose ("never a made-up pose": without it a wall–ceiling edge or a
  // door frame gave poses 0.5 m off with no sign of doubt). `aumer sim --preset thesis` turns it off to feed
  // the spline every answer, as the thesis robot did (the noise its chapter 7 results carry).
  bool thesis_runner_pair_check = true;
  // Answers below this confidence are refused (PoseEstimate::confidence): the pose is not supported.
  double min_confidence = 0.5;
  // A full search asked to measure the roll (CeilingEstimator::estimate) refuses a frame whose cross tees
  // show the camera rolled further than this beyond the mount's: at 1° the pose is 0.47° and 32 mm off, at
  // 1.5° 50 mm.
  double max_roll_offset_rad = 1.0 * M_PI / 180.0;
};

// "thesis" follows the code that ran (Appendix C, listing C.3); "thesis-chapter" binarises as the chapter
// text does (§6.5.1: 15 % and thinning) and follows the listing after that.
enum class EstimatorMethod { kDefault, kThesis, kThesisChapter };
inline bool is_thesis(EstimatorMethod method) {
  return method == EstimatorMethod::kThesis || method == EstimatorMethod::kThesisChapter;
}
std::optional<EstimatorMethod> parse_estimator_method(const std::string& name);
const char* to_string(EstimatorMethod method);

// One image line of a runner, in normalised undistorted image coordinates: line·(x, y, 1) = 0, (a, b) unit.
struct RunnerLine {
  Eigen::Vector3d line{0, 0, 0};
  double ceiling_x_over_h = 0.0;  // (X_runner − X_camera) / ceiling distance: where the line's plane meets it
  int samples = 0;                // profile rows (or columns) that support the line
  double rms_px = 0.0;            // residual of those samples about the line
  // Fraction of the line's length inside the image that supports it: a runner is continuous (≈ 1), a door
  // lintel, a panel edge or a sign that happens to point at the vanishing point is not.
  double coverage = 0.0;
  double darkness = 0.0;  // mean depth of the dark ridge below the tile on either side, gray levels
};

// Where the previous frame and the odometry expect the runners (tracking mode).
struct TrackingPrior {
  double camera_yaw_rad = 0.0;
  double elevation_rad = 0.0;
  double left_ceiling_x_over_h = 0.0;
  double right_ceiling_x_over_h = 0.0;
};

struct PoseEstimate {
  bool ok = false;
  std::string error;           // why there is no pose, when !ok
  bool tracked = false;        // found by the tracking search around a prior (else by the full-image search)
  double heading_rad = 0.0;    // vehicle heading θ, CCW from Y_w
  double lateral_m = 0.0;      // vehicle X_w: right of the corridor centreline is positive
  double elevation_rad = 0.0;  // measured camera elevation above the horizontal
  double camera_yaw_rad = 0.0;
  double camera_lateral_m = 0.0;
  double ceiling_above_camera_m = 0.0;
  // How well the image supports the pose, 0–1. The default method: the product of the pair's continuity
  // (coverage), its ceiling distance against the cross tees' period (or, without visible tees, against the
  // nominal one) and its margin over the next distinct pair. The thesis method: its runner pair's spacing
  // against the known one, exp(−ln 2·(error / ceiling_tolerance)²), 0.5 at the tolerance (1 for every answer
  // when the runner-pair step is off: the listing has no measure of support). Answers below
  // EstimatorSettings::min_confidence are refused.
  double confidence = 0.0;
  // The ceiling distance measured from the cross tees' period between the runners; 0 when not visible.
  double tee_ceiling_m = 0.0;
  // The camera's roll about its optical axis beyond CameraMount::roll_rad, measured from the cross tees by a
  // full search asked to measure it (also on a frame refused for it); NaN where not measured.
  double roll_offset_rad = NAN;
  Eigen::Vector2d vp_normalized{0, 0};
  Eigen::Vector2d vp_px{0, 0};  // ideal pinhole projection of the vanishing direction
  RunnerLine left, right;
  int lines = 0;
  // The hypothetical points of §6.5.3 (one per runner, lookahead ahead of the camera), in distorted pixels.
  Eigen::Vector2d hypothetical_left_px{0, 0}, hypothetical_right_px{0, 0};

  // The prior the next frame should search around, given how the camera turned and moved sideways since.
  TrackingPrior predict(double camera_yaw_change_rad, double camera_lateral_change_m,
                        const CeilingModel& ceiling) const;
};

// Finishes a pose from two runner lines (normalised coordinates): vanishing point, angles, lateral position,
// ceiling check and the mount (eqs. 6.24–6.25, 6.51–6.54). `vp_direction` is the vanishing direction to use
// (the lines' intersection for the default method; the thesis' averaged point for its method).
PoseEstimate pose_from_runner_lines(const EstimatorSettings& settings, const RunnerLine& left,
                                    const RunnerLine& right, const Eigen::Vector3d& vp_direction);

// The team's method: gradient edges → vanishing-point vote over (yaw, elevation) → least-squares vanishing
// point → 1-D search of the lines through it → runner pairs checked by spacing and ceiling distance →
// sub-pixel centre lines from intensity profiles → pose. Keeps scratch buffers: one instance per thread.
class CeilingEstimator {
 public:
  explicit CeilingEstimator(const EstimatorSettings& settings);
  const EstimatorSettings& settings() const { return settings_; }

  // `gray` is 8-bit single channel with the configured size. With a prior the search is confined to where
  // the runners are expected; if that fails, a full search runs. With `measure_roll` a full search also
  // measures the camera's roll beyond the mount's from the cross tees (PoseEstimate::roll_offset_rad) and
  // refuses the frame beyond EstimatorSettings::max_roll_offset_rad: it costs about half as much again as
  // the full search (aumer_bench), so the engine asks for it until its first pose and once a second after
  // (judging the readings together: RollCheck), `aumer estimate` with --measure-roll.
  PoseEstimate estimate(const cv::Mat& gray, const TrackingPrior* prior = nullptr, bool measure_roll = false);

 private:
  struct Edge {
    float x, y;    // normalised undistorted position
    float tx, ty;  // unit line direction (perpendicular to the gradient) in normalised coordinates
    float gx, gy;  // image gradient direction, normalised coordinates
    float weight;
  };
  struct Candidate {
    double ceiling_x_over_h;
    double score;
  };

  bool extract_edges(const cv::Mat& gray, std::string& error);
  std::optional<Eigen::Vector2d> vote_vanishing_point() const;
  Eigen::Vector2d refine_vanishing_point(Eigen::Vector2d vp, double tolerance_rad) const;
  std::vector<Candidate> runner_candidates(const Eigen::Vector2d& vp, const TrackingPrior* prior) const;
  // How well the pose's ceiling distance is supported, 0–1; measures the tees' period into `tee_ceiling`
  // (once per frame) when needed, and records it in the pose.
  double ceiling_support(PoseEstimate& pose, std::optional<std::optional<double>>& tee_ceiling) const;
  // The ceiling distance from the period of the cross tees seen between two runner lines (ceiling X/h of
  // each), or nullopt when no clear period is seen.
  std::optional<double> tee_ceiling_distance(const Eigen::Matrix3d& camera_in_world, double left_x_over_h,
                                             double right_x_over_h) const;
  // The same, and with `roll_at` (the pose's camera angles and ceiling distance, near which the period is
  // sought) the camera's roll about its optical axis beyond the mount's, from the tees on the two sides of
  // the pair; NaN when the two sides do not match clearly.
  struct TeePattern {
    double ceiling_m = 0.0;
    double roll_offset_rad = NAN;
  };
  struct RollAt {
    double yaw_rad, elevation_rad, ceiling_m;
  };
  std::optional<TeePattern> tee_pattern(const Eigen::Matrix3d& camera_in_world, double left_x_over_h,
                                        double right_x_over_h, const RollAt* roll_at) const;
  // Follows the runner line at ceiling X/h along the image (profiles across it). `search_px` > 0 first looks
  // for the darkest pixel within that distance of the line in each row (tracking from a prediction).
  std::optional<RunnerLine> refine_runner(const cv::Mat& gray, const Eigen::Matrix3d& camera_in_world,
                                          double ceiling_x_over_h, int search_px = 0) const;
  // Tracking without edges: the runners followed from the prior's lines; not ok when they are not there.
  PoseEstimate track(const cv::Mat& gray, const TrackingPrior& prior);
  // On failure `strongest` receives the refined lines of the best-supported candidates (up to three).
  PoseEstimate search(const cv::Mat& gray, const Eigen::Vector2d& vp, const TrackingPrior* prior,
                      std::vector<RunnerLine>* strongest = nullptr, bool measure_roll = false);

  EstimatorSettings settings_;
  LevelCamera camera_;                 // the configured camera, turned back by the mount's roll
  std::vector<cv::Vec2f> normalized_;  // per pixel: undistorted normalised coordinates of the level camera
  cv::Mat blurred_, gradient_x_, gradient_y_;
  std::vector<Edge> edges_;
  double contrast_floor_ = 10.0;  // minimum runner darkness, from the image's noise level
  bool tracking_ready_ = false;   // contrast_floor_ has been measured (a full search ran)
};

// The thesis' estimator as it ran (`Homography.m`, listing C.3; steps in thesis_estimator.h): binarise,
// Hough peaks, slope filter, root-mean-square vanishing point, eqs. 6.24–6.25, one-line lateral position with
// the known ceiling distance; then a plausibility check of the vanishing point. The baseline the default
// method is measured against.
enum class ThesisVariant { kListing, kChapter };
PoseEstimate estimate_thesis(const EstimatorSettings& settings, const cv::Mat& gray,
                             ThesisVariant variant = ThesisVariant::kListing);
inline ThesisVariant thesis_variant(EstimatorMethod method) {
  return method == EstimatorMethod::kThesisChapter ? ThesisVariant::kChapter : ThesisVariant::kListing;
}

}  // namespace aumer::vision
