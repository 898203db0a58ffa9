// The steps of Homography.m (Appendix C, listing C.3) pinned on hand-made images and lines.
#include "core/vision/thesis_estimator.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <cstdio>
#include <opencv2/imgproc.hpp>
#include <random>

#include "core/control/drive_command.h"
#include "core/control/pose_tracker.h"
#include "core/sim/ceiling_renderer.h"
#include "core/vision/camera_model.h"
#include "core/vision/ceiling_estimator.h"

namespace aumer::vision::thesis {
namespace {

constexpr double kDeg = M_PI / 180.0;

TEST(ThesisListing, BinarisesAtFiftyFivePercentAndInverts) {
  // im2bw(I, .55) sets I > 140.25; the inversion makes the rest (the dark runners) the features.
  cv::Mat gray(1, 4, CV_8U);
  gray.at<std::uint8_t>(0, 0) = 0;
  gray.at<std::uint8_t>(0, 1) = 140;
  gray.at<std::uint8_t>(0, 2) = 141;
  gray.at<std::uint8_t>(0, 3) = 255;
  const cv::Mat f = binarise(gray, 0.55, false);
  EXPECT_EQ(f.at<std::uint8_t>(0, 0), 255);
  EXPECT_EQ(f.at<std::uint8_t>(0, 1), 255);
  EXPECT_EQ(f.at<std::uint8_t>(0, 2), 0);
  EXPECT_EQ(f.at<std::uint8_t>(0, 3), 0);
  // The chapter's 15 %: 38 is a feature, 39 is not.
  gray.at<std::uint8_t>(0, 1) = 38;
  gray.at<std::uint8_t>(0, 2) = 39;
  const cv::Mat c = binarise(gray, 0.15, false);
  EXPECT_EQ(c.at<std::uint8_t>(0, 1), 255);
  EXPECT_EQ(c.at<std::uint8_t>(0, 2), 0);
}

TEST(ThesisListing, NoThinningInTheListingThinningInTheChapter) {
  // A 7-pixel-wide dark bar: the listing keeps all of it, the chapter variant thins it to a stroke.
  cv::Mat gray(60, 60, CV_8U, cv::Scalar(200));
  cv::rectangle(gray, cv::Rect(27, 5, 7, 50), cv::Scalar(20), cv::FILLED);
  EXPECT_EQ(cv::countNonZero(binarise(gray, 0.55, false)), 7 * 50);
  const int thinned = cv::countNonZero(binarise(gray, 0.15, true));
  EXPECT_GT(thinned, 30);
  EXPECT_LT(thinned, 2 * 50);
}

TEST(ThesisListing, HoughFollowsMatlabAxes) {
  // A vertical line at column 10: θ = 0, ρ = 10, one vote per pixel; a horizontal one at row 7: θ = −90°,
  // ρ = −7 (MATLAB's θ runs over [−90°, 89°]).
  cv::Mat f(40, 30, CV_8U, cv::Scalar(0));
  cv::line(f, {10, 5}, {10, 34}, 255);
  const HoughTransform h = hough(f);
  EXPECT_EQ(h.rho_max, static_cast<int>(std::ceil(std::hypot(29.0, 39.0))));
  EXPECT_EQ(h.votes.at<int>(10 + h.rho_max, 90), 30);
  cv::Mat g(40, 30, CV_8U, cv::Scalar(0));
  cv::line(g, {2, 7}, {21, 7}, 255);
  EXPECT_EQ(hough(g).votes.at<int>(-7 + h.rho_max, 0), 20);
}

TEST(ThesisListing, SixPeaksAtMostWithTheirNeighbourhood) {
  // Eight vertical lines of decreasing length, 40 px apart, plus one 10 px beside the strongest: houghpeaks
  // with [39 15] suppresses the close one (±19 ρ bins) and stops at six.
  cv::Mat f(200, 400, CV_8U, cv::Scalar(0));
  for (int i = 0; i < 8; ++i)
    cv::line(f, {20 + 45 * i, 0}, {20 + 45 * i, 180 - 10 * i}, 255);
  cv::line(f, {30, 0}, {30, 175}, 255);
  const HoughTransform h = hough(f);
  double strongest = 0;
  cv::minMaxLoc(h.votes, nullptr, &strongest);
  const auto peaks = houghpeaks(h, 6, static_cast<int>(std::ceil(0.2 * strongest)), 39, 15);
  ASSERT_EQ(peaks.size(), 6u);
  for (int i = 0; i < 6; ++i) {
    EXPECT_DOUBLE_EQ(peaks[i].rho_px, 20 + 45 * i) << i;
    EXPECT_DOUBLE_EQ(peaks[i].theta_deg, 0.0) << i;
  }
  // The threshold: at 0.96 of the maximum (174 votes) only the strongest line (181) is left; the 176-vote
  // line beside it is in its neighbourhood and the next (171) is below.
  EXPECT_EQ(houghpeaks(h, 6, static_cast<int>(std::ceil(0.96 * strongest)), 39, 15).size(), 1u);
}

TEST(ThesisListing, PeakTiesGoToTheFirstCellInColumnMajorOrder) {
  // max(H(:)) scans MATLAB's column-major H: of two equal maxima the one at the lower θ comes first, even
  // when its ρ is higher. Hand-made votes: (ρ bin 30, θ −80°) and (ρ bin 2, θ 40°), both 9.
  HoughTransform h;
  h.rho_max = 20;
  h.votes = cv::Mat::zeros(41, 180, CV_32S);
  h.votes.at<int>(30, 10) = 9;
  h.votes.at<int>(2, 130) = 9;
  const auto peaks = houghpeaks(h, 2, 1, 3, 3);
  ASSERT_EQ(peaks.size(), 2u);
  EXPECT_DOUBLE_EQ(peaks[0].theta_deg, -80.0);
  EXPECT_DOUBLE_EQ(peaks[0].rho_px, 10.0);
  EXPECT_DOUBLE_EQ(peaks[1].theta_deg, 40.0);
  EXPECT_DOUBLE_EQ(peaks[1].rho_px, -18.0);
}

TEST(ThesisListing, SlopeFilterKeepsSteeperThanOnePointTwoFive) {
  // M = cot β: β = 38° gives 1.28 (kept), 39° gives 1.23 (dropped), −30° gives −1.73 (kept), 45° gives 1.
  const std::vector<HoughPeak> peaks = {{50, 38, 10}, {50, 39, 9}, {50, -30, 8}, {50, 45, 7}, {50, 0, 6}};
  const auto lines = slope_filter(peaks, 1.25);
  ASSERT_EQ(lines.size(), 3u);
  // sortrows(MB, 1): ascending M, the vertical line (MATLAB's tan(π/2) = +1.6e16) last.
  EXPECT_NEAR(lines[0].slope, -std::sqrt(3.0), 1e-9);
  EXPECT_NEAR(lines[1].slope, 1.0 / std::tan(38 * kDeg), 1e-9);
  EXPECT_GT(lines[2].slope, 1e15);
  // y = −M·x + B is the Hough line.
  const SlopeLine& l = lines[0];
  const double x = 12.0, y = -l.slope * x + l.intercept;
  EXPECT_NEAR(x * std::cos(-30 * kDeg) + y * std::sin(-30 * kDeg), 50.0, 1e-9);
}

SlopeLine through(const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  SlopeLine l;
  l.line_px = Eigen::Vector3d(a.x(), a.y(), 1).cross(Eigen::Vector3d(b.x(), b.y(), 1));
  return l;
}

TEST(ThesisListing, VanishingPointIsTheRootMeanSquareOfCandidatesBelowRow240) {
  // Three lines: 1 and 2 meet at (100, 300), 1 and 3 at (200, 400), 2 and 3 at (150, 100), which is inside
  // the image rows (y ≤ 240) and so no candidate. Another meeting at x = 700 (beyond 640) is none either.
  const Eigen::Vector2d p12(100, 300), p13(200, 400), p23(150, 100);
  const std::vector<SlopeLine> lines = {through(p12, p13), through(p12, p23), through(p13, p23)};
  const auto vp = rms_vanishing_point(lines, 640, 240);
  ASSERT_TRUE(vp);
  EXPECT_EQ(vp->candidates, 2);
  EXPECT_NEAR(vp->px.x(), std::sqrt((100.0 * 100 + 200.0 * 200) / 2), 1e-9);  // not the mean 150
  EXPECT_NEAR(vp->px.y(), std::sqrt((300.0 * 300 + 400.0 * 400) / 2), 1e-9);
  const std::vector<SlopeLine> far = {through({700, 300}, {600, 0}), through({700, 300}, {800, 0})};
  EXPECT_FALSE(rms_vanishing_point(far, 640, 240));
  const std::vector<SlopeLine> above = {through({100, 200}, {0, 0}), through({100, 200}, {200, 0})};
  EXPECT_FALSE(rms_vanishing_point(above, 640, 240));
}

TEST(ThesisListing, OneLineAndTheCeilingDistanceGiveTheLateralPosition) {
  // A runner 0.3 m left of the camera, 2 m above it: its interpretation plane contains the camera and the
  // runner direction Y, normal n = Y × (ΔX, 0, h). Seen through any camera rotation R, R·(Rᵀn) recovers ΔX.
  const double dx = -0.3, h = 2.0;
  const Eigen::Vector3d n = Eigen::Vector3d::UnitY().cross(Eigen::Vector3d(dx, 0, h));
  const Eigen::Matrix3d R = camera_rotation_in_world(5 * kDeg, 27.9 * kDeg);
  const Eigen::Vector3d in_camera = R.transpose() * n;
  EXPECT_NEAR(runner_offset_from_camera(R * in_camera, 1.2, h), dx, 1e-12);
  // The known ceiling distance scales the answer: the same line read with 1 m gives half of it.
  EXPECT_NEAR(runner_offset_from_camera(n, 1.2, 1.0), dx / 2, 1e-12);
}

struct ListingTally {
  int frames = 0, answered = 0, wrong = 0;
  double heading_sq_deg2 = 0.0;
  double heading_rms_deg() const { return answered ? std::sqrt(heading_sq_deg2 / answered) : NAN; }
};

// The listing on clean renders of `scene` at the render presets' poses: heading ±12°, lateral ±0.25 m, the
// mount's elevation ±1.5°, anywhere along 10 m of corridor.
ListingTally run_listing_on(const sim::CeilingScene& scene, int frames, bool runner_pair_check = true,
                            double mount_roll_deg = 0.0) {
  EstimatorSettings settings;
  settings.thesis_runner_pair_check = runner_pair_check;
  settings.mount.roll_rad = mount_roll_deg * kDeg;
  sim::CeilingRenderer renderer(settings.camera, scene);
  std::mt19937 rng(11);
  auto uniform = [&](double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(rng); };
  ListingTally tally;
  for (int i = 0; i < frames; ++i) {
    const VehiclePose truth{uniform(-0.25, 0.25), uniform(0, 10), uniform(-12, 12) * kDeg};
    CameraMount mount = settings.mount;
    mount.elevation_rad += uniform(-1.5, 1.5) * kDeg;
    const PoseEstimate e = estimate_thesis(
        settings, renderer.render(camera_in_world(truth, mount), sim::SensorEffects::clean()));
    ++tally.frames;
    if (!e.ok) continue;
    ++tally.answered;
    const double heading_error_deg = (e.heading_rad - truth.heading_rad) / kDeg;
    tally.heading_sq_deg2 += heading_error_deg * heading_error_deg;
    tally.wrong += std::abs(heading_error_deg) > 1.0 || std::abs(e.lateral_m - truth.x_m) > 0.05;
  }
  return tally;
}

TEST(ThesisListing, AnswersMostFramesOfTheThesisLabWithinTwoDegrees) {
  // GIVEN the thesis' lab (light walls and doors: at the listing's 0.55 only the runners, the cross tees,
  // the wall-ceiling strips and the door frames are dark, as §7.4 describes its images)
  const ListingTally lab = run_listing_on(sim::CeilingScene::thesis_lab(), 60);
  std::printf("listing on the thesis lab: %d of %d answered, heading RMS %.3f°, %d off by > 1° or 50 mm\n",
              lab.answered, lab.frames, lab.heading_rms_deg(), lab.wrong);
  // THEN most frames are answered, with the heading RMS within 2° (the bound; measured 0.11°, so
  // also within half a degree), and none is wrong
  EXPECT_GT(lab.answered, lab.frames / 2);
  EXPECT_LT(lab.heading_rms_deg(), 2.0);
  EXPECT_LT(lab.heading_rms_deg(), 0.5);
  EXPECT_EQ(lab.wrong, 0);
  // …where the listing as it ran (no runner-pair step, as `aumer sim --preset thesis` feeds the spline)
  // answers a few more, some wrong: its B(1) is sometimes a wall strip or a door frame (measured: 45 of 60,
  // one wrong, against 44 and none)
  const ListingTally as_ran = run_listing_on(sim::CeilingScene::thesis_lab(), 60, false);
  std::printf("listing as it ran on the thesis lab: %d of %d answered, %d off by > 1° or 50 mm\n",
              as_ran.answered, as_ran.frames, as_ran.wrong);
  EXPECT_GE(as_ran.answered, lab.answered);
  EXPECT_GT(as_ran.wrong, 0);
  EXPECT_LE(as_ran.wrong, as_ran.answered / 10);
  // …while the default scene's mid-grey door leaves (112 gray levels, under the threshold) are blobs whose
  // Hough peaks outvote the runners: the door frames and shadows §7.4 names as the listing's artifacts
  const ListingTally grey_doors = run_listing_on(sim::CeilingScene{}, 60);
  std::printf("listing with mid-grey doors: %d of %d answered\n", grey_doors.answered, grey_doors.frames);
  EXPECT_LT(grey_doors.answered, lab.answered);
}

TEST(ThesisListing, AMountRollSetInTheConfigIsTakenOutAfterTheHoughStep) {
  // GIVEN the thesis' lab seen by a camera rolled 3° on its mount, and the roll configured
  const ListingTally lab = run_listing_on(sim::CeilingScene::thesis_lab(), 60, true, 3.0);
  std::printf(
      "listing on the thesis lab, camera rolled 3°: %d of %d answered, heading RMS %.3f°, %d off by > 1° "
      "or 50 mm\n",
      lab.answered, lab.frames, lab.heading_rms_deg(), lab.wrong);
  // THEN it is answered as the level camera's frames are (above: most, within half a degree, none wrong)
  EXPECT_GT(lab.answered, lab.frames / 2);
  EXPECT_LT(lab.heading_rms_deg(), 0.5);
  EXPECT_EQ(lab.wrong, 0);
}

TEST(ThesisController, KappaZeroWithTheListingsRadiusClampAndNoLoopGuard) {
  using namespace control;
  // Nearly on the line: the radius would exceed 1024 in, so it is clamped and the curvature is 1/26 m.
  const SteeringCommand near = thesis_spline_steering({0.001, 0.0, 0.0}, 0.0, 1.2, 1.524);
  EXPECT_NEAR(std::abs(near.curvature_per_m), 1.0 / kThesisMaxTurningRadius_m, 1e-12);
  EXPECT_NEAR(thesis_spline_steering({0.0, 0.0, 0.0}, 0.0, 1.2, 1.524).curvature_per_m,
              1.0 / kThesisMaxTurningRadius_m, 1e-12);  // r = +Inf → +1024 in
  // Off the line: κ(0) of the spline, as the guarded law gives where the spline does not loop.
  const TrackerPose off{0.2, 0.0, 0.0};
  EXPECT_DOUBLE_EQ(thesis_spline_steering(off, 0.0, 1.2, 1.524).curvature_per_m,
                   cardinal_spline_steering(off, 0.0, 1.2, 1.524).curvature_per_m);
  // Where the spline loops (a long tangent, a large heading error) the guarded law falls back to pure
  // pursuit; the thesis law keeps κ(0), with its sign.
  const TrackerPose looping{0.3, 0.0, 40 * kDeg};
  const SteeringCommand guarded = cardinal_spline_steering(looping, 0.0, 1.2, 6.0);
  ASSERT_TRUE(guarded.spline_degenerate);
  const SteeringCommand thesis = thesis_spline_steering(looping, 0.0, 1.2, 6.0);
  EXPECT_FALSE(thesis.spline_degenerate);
  EXPECT_DOUBLE_EQ(thesis.curvature_per_m, make_tracking_spline(looping, 0.0, 1.2, 6.0).curvature(0.0));
  EXPECT_NE(std::signbit(thesis.curvature_per_m), std::signbit(guarded.curvature_per_m));
  // By name.
  Controller c;
  ASSERT_TRUE(parse_controller("thesis-spline", c));
  EXPECT_EQ(c, Controller::kThesisSpline);
  EXPECT_STREQ(to_string(c), "thesis-spline");
  EXPECT_DOUBLE_EQ(steer(c, off, 0.0, 1.2, 1.524).curvature_per_m,
                   thesis_spline_steering(off, 0.0, 1.2, 1.524).curvature_per_m);
}

}  // namespace
}  // namespace aumer::vision::thesis
