// The ceiling pose estimator: exact recovery from synthetic lines, round trips through rendered images,
// robustness, tracking, refusals, and the thesis baseline.
#include <gtest/gtest.h>

#include <Eigen/Dense>

#include <cmath>
#include <random>

#include "core/sim/ceiling_renderer.h"
#include "core/vision/ceiling_estimator.h"

namespace aumer::vision {
namespace {

constexpr double kDeg = M_PI / 180.0;

struct TruePose {
  double heading_rad, lateral_m, elevation_rad;
};

// Camera pose in the world for a vehicle pose and the mount (inverse of eqs. 6.51–6.54).
sim::CameraPoseInWorld camera_pose(const EstimatorSettings& s, const TruePose& t, double y_m = 3.0) {
  sim::CameraPoseInWorld pose;
  const Eigen::Vector3d& p = s.mount.position_m;
  pose.x_m = t.lateral_m + std::cos(t.heading_rad) * p.x() - std::sin(t.heading_rad) * p.y();
  pose.y_m = y_m;
  pose.yaw_rad = t.heading_rad + s.mount.pan_rad;
  pose.elevation_rad = t.elevation_rad;
  return pose;
}

// The exact image line of the runner at world X = runner_x for a camera pose (the plane through the camera
// centre containing the runner, in normalised coordinates).
Eigen::Vector3d exact_runner_line(const sim::CameraPoseInWorld& pose, double runner_x, double ceiling_m) {
  const Eigen::Matrix3d R = camera_rotation_in_world(pose.yaw_rad, pose.elevation_rad);
  const Eigen::Vector3d normal_world =
      Eigen::Vector3d(runner_x - pose.x_m, 0.0, ceiling_m).cross(Eigen::Vector3d::UnitY());
  const Eigen::Vector3d l = R.transpose() * normal_world;
  return l / l.head<2>().norm();
}

TEST(PoseFromRunnerLines, RecoversThePoseExactlyWithAMountOffsetAndPan) {
  // GIVEN a camera mounted 0.1 m right, 0.2 m forward, panned 5°, and a vehicle at θ = 7°, x = −0.12 m
  EstimatorSettings settings;
  settings.mount.position_m = {0.1, 0.2, 0.4};
  settings.mount.pan_rad = 5 * kDeg;
  const TruePose truth{7 * kDeg, -0.12, 29 * kDeg};
  const auto pose = camera_pose(settings, truth);
  const double h = 2.006, d = settings.ceiling.runner_spacing_m;
  RunnerLine left, right;
  left.line = exact_runner_line(pose, -0.5 * d, h);
  right.line = exact_runner_line(pose, 0.5 * d, h);
  // WHEN the pose is recovered from the two lines and their intersection
  const PoseEstimate e = pose_from_runner_lines(settings, left, right, left.line.cross(right.line));
  // THEN every quantity comes back to rounding error
  ASSERT_TRUE(e.ok) << e.error;
  EXPECT_NEAR(e.heading_rad, truth.heading_rad, 1e-12);
  EXPECT_NEAR(e.lateral_m, truth.lateral_m, 1e-12);
  EXPECT_NEAR(e.elevation_rad, truth.elevation_rad, 1e-12);
  EXPECT_NEAR(e.ceiling_above_camera_m, h, 1e-12);
  EXPECT_NEAR(e.camera_lateral_m, pose.x_m, 1e-12);
  // The lines' planes meet the ceiling at X/h of the runners.
  EXPECT_NEAR(e.left.ceiling_x_over_h, (-0.5 * d - pose.x_m) / h, 1e-12);
  // The hypothetical points (§6.5.3) lie on their runner lines.
  const CameraIntrinsics& camera = settings.camera;
  const Eigen::Vector2d q = camera.pixel_to_normalized(e.hypothetical_left_px);
  EXPECT_NEAR(left.line.dot(Eigen::Vector3d(q.x(), q.y(), 1.0)), 0.0, 1e-12);
}

TEST(PoseFromRunnerLines, RefusesAPairThatImpliesTheWrongCeiling) {
  EstimatorSettings settings;
  const auto pose = camera_pose(settings, {0.0, 0.0, 27.9 * kDeg});
  RunnerLine left, right;
  // Lines 0.5 m apart while the runners are 0.91 m apart: the ceiling would be 1.1 m away.
  left.line = exact_runner_line(pose, -0.25, 2.006);
  right.line = exact_runner_line(pose, 0.25, 2.006);
  const PoseEstimate e = pose_from_runner_lines(settings, left, right, left.line.cross(right.line));
  EXPECT_FALSE(e.ok);
  EXPECT_NE(e.error.find("ceiling"), std::string::npos);
}

struct RenderCase {
  TruePose truth;
  sim::SensorEffects effects;
  sim::CeilingScene scene;
};

class RenderedRoundTrip : public ::testing::Test {
 protected:
  EstimatorSettings settings_;
  PoseEstimate run(CeilingEstimator& estimator, const RenderCase& c, const TrackingPrior* prior = nullptr) {
    const cv::Mat image =
        sim::render_ceiling(settings_.camera, camera_pose(settings_, c.truth), c.scene, c.effects);
    return estimator.estimate(image, prior);
  }
};

TEST_F(RenderedRoundTrip, CleanImagesGiveSubPixelPoses) {
  CeilingEstimator estimator(settings_);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> heading(-12, 12), lateral(-0.25, 0.25), elevation(26.5, 29.5);
  double heading_sq = 0, lateral_sq = 0;
  const int n = 12;
  for (int i = 0; i < n; ++i) {
    const TruePose truth{heading(rng) * kDeg, lateral(rng), elevation(rng) * kDeg};
    const PoseEstimate e = run(estimator, {truth, sim::SensorEffects::clean(), sim::CeilingScene{}});
    ASSERT_TRUE(e.ok) << i << ": " << e.error;
    heading_sq += std::pow(e.heading_rad - truth.heading_rad, 2);
    lateral_sq += std::pow(e.lateral_m - truth.lateral_m, 2);
    EXPECT_NEAR(e.elevation_rad, truth.elevation_rad, 0.05 * kDeg);
    EXPECT_NEAR(e.ceiling_above_camera_m, 2.006, 0.01);
  }
  // The acceptance bar of the clean set: heading RMS ≤ 0.02°, lateral RMS ≤ 1 mm.
  EXPECT_LT(std::sqrt(heading_sq / n), 0.02 * kDeg);
  EXPECT_LT(std::sqrt(lateral_sq / n), 0.001);
}

TEST_F(RenderedRoundTrip, RealisticCorridorWithLightsVentAndDoors) {
  CeilingEstimator estimator(settings_);
  sim::CeilingScene scene = sim::CeilingScene::corridor();
  scene.rects.push_back({-0.2, 0.1, 3.5, 3.8, 25.0});  // a dark vent
  sim::SensorEffects effects = sim::SensorEffects::realistic();
  int good = 0;
  const int n = 10;
  for (int i = 0; i < n; ++i) {
    effects.seed = 100 + i;
    effects.exposure = 0.6 + 0.07 * i;
    const TruePose truth{(-10 + 2.0 * i) * kDeg, 0.2 - 0.04 * i, 27.9 * kDeg};
    const PoseEstimate e = run(estimator, {truth, effects, scene});
    if (e.ok && std::abs(e.heading_rad - truth.heading_rad) < 0.2 * kDeg &&
        std::abs(e.lateral_m - truth.lateral_m) < 0.005)
      ++good;
  }
  EXPECT_GE(good, n - 1);
}

TEST_F(RenderedRoundTrip, LensDistortionFromTheConfigIsHonoured) {
  settings_.camera.distortion = {-0.28, 0.09, 0.0008, -0.0005, 0.0};
  CeilingEstimator estimator(settings_);
  const TruePose truth{6 * kDeg, -0.1, 28.5 * kDeg};
  const PoseEstimate e =
      run(estimator, {truth, sim::SensorEffects::realistic(), sim::CeilingScene::corridor()});
  ASSERT_TRUE(e.ok) << e.error;
  EXPECT_NEAR(e.heading_rad, truth.heading_rad, 0.1 * kDeg);
  EXPECT_NEAR(e.lateral_m, truth.lateral_m, 0.003);
}

TEST_F(RenderedRoundTrip, TrackingFollowsAVideoAndFallsBackWhenLost) {
  CeilingEstimator estimator(settings_);
  sim::SensorEffects effects = sim::SensorEffects::realistic();
  std::optional<PoseEstimate> previous;
  int tracked = 0;
  for (int frame = 0; frame < 8; ++frame) {
    effects.seed = 200 + frame;
    const TruePose truth{(2.0 - 0.5 * frame) * kDeg, 0.05 + 0.01 * frame, 27.9 * kDeg};
    TrackingPrior prior;
    if (previous) prior = previous->predict(-0.5 * kDeg, 0.01, settings_.ceiling);
    const PoseEstimate e =
        run(estimator, {truth, effects, sim::CeilingScene::corridor()}, previous ? &prior : nullptr);
    ASSERT_TRUE(e.ok) << frame << ": " << e.error;
    EXPECT_NEAR(e.heading_rad, truth.heading_rad, 0.2 * kDeg);
    EXPECT_NEAR(e.lateral_m, truth.lateral_m, 0.005);
    tracked += e.tracked;
    previous = e;
  }
  EXPECT_EQ(tracked, 7);  // every frame after the first
  // A prior far from the truth (lost track): the full search takes over and still finds the pose.
  TrackingPrior wrong{0.3, 27.9 * kDeg, -1.2, -0.7};
  const TruePose truth{-3 * kDeg, 0.0, 27.9 * kDeg};
  const PoseEstimate e = run(estimator, {truth, effects, sim::CeilingScene::corridor()}, &wrong);
  ASSERT_TRUE(e.ok) << e.error;
  EXPECT_FALSE(e.tracked);
  EXPECT_NEAR(e.heading_rad, truth.heading_rad, 0.2 * kDeg);
}

TEST(CeilingEstimator, GivesNoPoseWithoutBothRunners) {
  EstimatorSettings settings;
  CeilingEstimator estimator(settings);
  const CameraIntrinsics& camera = settings.camera;
  // A blank ceiling, a lens cap, pure noise.
  cv::Mat blank(camera.height, camera.width, CV_8U, cv::Scalar(200));
  EXPECT_FALSE(estimator.estimate(blank).ok);
  cv::Mat cap(camera.height, camera.width, CV_8U, cv::Scalar(3));
  const PoseEstimate capped = estimator.estimate(cap);
  EXPECT_FALSE(capped.ok);
  EXPECT_FALSE(capped.error.empty());
  cv::Mat noise(camera.height, camera.width, CV_8U);
  cv::randn(noise, 128, 30);
  EXPECT_FALSE(estimator.estimate(noise).ok);
  // One runner only (the other removed from the scene).
  sim::CeilingScene one_runner;
  one_runner.runner_spacing_m = 3.0;  // both runners behind the walls...
  one_runner.extra_parallel_lines_x_m = {0.455};
  one_runner.extra_line_gray = 45;
  one_runner.extra_line_width_m = 0.012;
  const cv::Mat single = sim::render_ceiling(camera, {}, one_runner, sim::SensorEffects::realistic());
  EXPECT_FALSE(estimator.estimate(single).ok);
  // A wall: looking sideways at the corridor wall with its door.
  sim::CameraPoseInWorld at_wall;
  at_wall.yaw_rad = 90 * kDeg;
  at_wall.elevation_rad = 5 * kDeg;
  const cv::Mat wall =
      sim::render_ceiling(camera, at_wall, sim::CeilingScene::corridor(), sim::SensorEffects::realistic());
  EXPECT_FALSE(estimator.estimate(wall).ok);
  // Wrong size and type are named.
  cv::Mat small(100, 100, CV_8U, cv::Scalar(0));
  EXPECT_NE(estimator.estimate(small).error.find("100x100"), std::string::npos);
}

TEST(ThesisMethod, FindsCleanPosesWithinItsHoughResolution) {
  EstimatorSettings settings;
  sim::CeilingScene scene;
  scene.cross_tee_spacing_m = 0;  // the thesis' Fig. 6.4 scene: runners dominant
  scene.door_spacing_m = 0;
  const TruePose truth{4 * kDeg, 0.08, 27.9 * kDeg};
  const cv::Mat image =
      sim::render_ceiling(settings.camera, camera_pose(settings, truth), scene, sim::SensorEffects::clean());
  const PoseEstimate e = estimate_thesis(settings, image);
  ASSERT_TRUE(e.ok) << e.error;
  EXPECT_NEAR(e.heading_rad, truth.heading_rad, 2.0 * kDeg);
  EXPECT_NEAR(e.lateral_m, truth.lateral_m, 0.1);
  // …and under more light, where the runners are above 38 gray levels, the chapter's fixed 15 % threshold
  // finds nothing while the listing's 0.55 (and the default method) still answer.
  const cv::Mat bright = sim::render_ceiling(settings.camera, camera_pose(settings, truth), scene, [] {
    sim::SensorEffects brighter = sim::SensorEffects::clean();
    brighter.exposure = 1.6;
    return brighter;
  }());
  EXPECT_FALSE(estimate_thesis(settings, bright, ThesisVariant::kChapter).ok);
  const PoseEstimate listing = estimate_thesis(settings, bright);
  ASSERT_TRUE(listing.ok) << listing.error;
  EXPECT_NEAR(listing.heading_rad, truth.heading_rad, 2.0 * kDeg);
  CeilingEstimator estimator(settings);
  EXPECT_TRUE(estimator.estimate(bright).ok);
}

TEST(ThesisMethod, AnswersNoPoseWhenItsVanishingPointIsImplausible) {
  // GIVEN the thesis' clean scene, seen once from the nominal mount and once tilted 12° higher: the camera is
  // rigidly mounted (§7.4: 62.1° ± 0.88° from vertical), so a vanishing point implying such a tilt is an
  // artifact of the line extraction, not a pose (the hard-preset failure: elevation 12° off, "ok").
  EstimatorSettings settings;
  sim::CeilingScene scene;
  scene.cross_tee_spacing_m = 0;
  scene.door_spacing_m = 0;
  const TruePose nominal{2 * kDeg, 0.05, 27.9 * kDeg};
  const TruePose tilted{2 * kDeg, 0.05, 39.9 * kDeg};
  const auto render = [&](const TruePose& t) {
    return sim::render_ceiling(settings.camera, camera_pose(settings, t), scene, sim::SensorEffects::clean());
  };
  // WHEN the thesis method estimates both
  const PoseEstimate good = estimate_thesis(settings, render(nominal));
  const PoseEstimate off = estimate_thesis(settings, render(tilted));
  // THEN the nominal view gives its pose, and the tilted one no pose, with the reason
  ASSERT_TRUE(good.ok) << good.error;
  EXPECT_NEAR(good.elevation_rad, nominal.elevation_rad, 1.5 * kDeg);
  EXPECT_FALSE(off.ok);
  EXPECT_NE(off.error.find("elevation"), std::string::npos) << off.error;
  // …and within the tolerance (here widened to 20°) the same image is a pose again, with the higher
  // elevation.
  settings.thesis_elevation_tolerance_rad = 20 * kDeg;
  const PoseEstimate widened = estimate_thesis(settings, render(tilted));
  ASSERT_TRUE(widened.ok) << widened.error;
  EXPECT_NEAR(widened.elevation_rad, tilted.elevation_rad, 2 * kDeg);
}

TEST(ThesisMethod, GivesNoPoseWithoutARunnerPair) {
  // GIVEN the thesis' lab with its main runners painted out (tile gray), so that only the walls, their
  // strips, the door frames and the cross tees remain, seen from the render presets' poses
  sim::CeilingScene no_runners = sim::CeilingScene::thesis_lab();
  no_runners.runner_gray = no_runners.tile_gray;
  EstimatorSettings checked;
  EstimatorSettings as_ran = checked;
  as_ran.thesis_runner_pair_check = false;
  std::mt19937 rng(5);
  auto uniform = [&](double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(rng); };
  int made_up = 0;
  for (int i = 0; i < 40; ++i) {
    const TruePose truth{uniform(-12, 12) * kDeg, uniform(-0.25, 0.25), 27.9 * kDeg};
    const cv::Mat image = sim::render_ceiling(checked.camera, camera_pose(checked, truth, uniform(0, 10)),
                                              no_runners, sim::SensorEffects::clean());
    // WHEN the thesis method estimates it, with the runner-pair step and as the listing ran
    const PoseEstimate e = estimate_thesis(checked, image);
    const PoseEstimate listing = estimate_thesis(as_ran, image);
    // THEN there is never a pose, and the reason says why when the listing alone would have answered
    EXPECT_FALSE(e.ok) << "frame " << i << ": lateral " << e.lateral_m << " m (truth " << truth.lateral_m
                       << ")";
    // (the spacing tolerance holds even when no confidence is asked for)
    EstimatorSettings accept_any = checked;
    accept_any.min_confidence = 0.0;
    EXPECT_FALSE(estimate_thesis(accept_any, image).ok) << "frame " << i;
    if (listing.ok) {
      ++made_up;
      EXPECT_NE(e.error.find("no runner pair"), std::string::npos) << e.error;
      EXPECT_DOUBLE_EQ(listing.confidence, 1.0);  // the listing has no measure of doubt
    }
  }
  // …where the listing alone makes poses up from the walls and tees
  std::printf("the listing alone answered %d of 40 frames without runners\n", made_up);
  EXPECT_GT(made_up, 0);
  // …and with the runners there the pair is both runners, one spacing apart, with the listing's pose
  const TruePose truth{4 * kDeg, 0.08, 27.9 * kDeg};
  sim::CeilingScene scene;
  scene.cross_tee_spacing_m = 0;
  scene.door_spacing_m = 0;
  const cv::Mat image =
      sim::render_ceiling(checked.camera, camera_pose(checked, truth), scene, sim::SensorEffects::clean());
  const PoseEstimate e = estimate_thesis(checked, image);
  const PoseEstimate listing = estimate_thesis(as_ran, image);
  ASSERT_TRUE(e.ok) << e.error;
  ASSERT_TRUE(listing.ok) << listing.error;
  EXPECT_EQ(e.lateral_m, listing.lateral_m);
  EXPECT_EQ(e.heading_rad, listing.heading_rad);
  EXPECT_NEAR((e.right.ceiling_x_over_h - e.left.ceiling_x_over_h) * e.ceiling_above_camera_m, 0.91,
              0.15 * 0.91);
  EXPECT_GE(e.confidence, checked.min_confidence);
  EXPECT_LE(e.confidence, 1.0);
  // …and its hypothetical points (§6.5.3) where the default method, exact on this clean frame, puts them
  const PoseEstimate reference = CeilingEstimator(checked).estimate(image);
  ASSERT_TRUE(reference.ok) << reference.error;
  EXPECT_LT((e.hypothetical_left_px - reference.hypothetical_left_px).norm(), 10.0);
  EXPECT_LT((e.hypothetical_right_px - reference.hypothetical_right_px).norm(), 10.0);
  EXPECT_EQ(listing.hypothetical_left_px, e.hypothetical_left_px);
  // …and a confidence asked for above the pair's is refused with that reason, not the spacing's
  EstimatorSettings demanding = checked;
  demanding.min_confidence = std::nextafter(e.confidence, 2.0);
  const PoseEstimate refused = estimate_thesis(demanding, image);
  EXPECT_FALSE(refused.ok);
  EXPECT_EQ(refused.error.rfind("low confidence", 0), 0u) << refused.error;
}

TEST(ThesisMethod, KeepsEveryRightListingAnswerAtTheCorridorCentre) {
  // GIVEN the thesis' lab seen from the corridor centre, heading 0 (the console's start pose), where the two
  // runners' Hough cells tie and three cross tees take three of the six peaks: one runner is often the
  // seventh, and then B(1) is either the other runner (the listing right) or the wall edge (0.5 m off)
  EstimatorSettings checked;
  EstimatorSettings as_ran = checked;
  as_ran.thesis_runner_pair_check = false;
  sim::CeilingRenderer renderer(checked.camera, sim::CeilingScene::thesis_lab());
  int right = 0, wrong = 0;
  for (int i = 0; i < 40; ++i) {
    const VehiclePose truth{0.0, 0.25 * i, 0.0};
    const cv::Mat image = renderer.render(camera_in_world(truth, checked.mount), sim::SensorEffects::clean());
    // WHEN the thesis method estimates it with the runner-pair step and as the listing ran
    const PoseEstimate e = estimate_thesis(checked, image);
    const PoseEstimate listing = estimate_thesis(as_ran, image);
    // THEN every right answer of the listing is kept, the same pose (the missing runner is found in the
    // votes where the pair puts it), and every wrong one is refused
    if (!listing.ok) continue;
    if (std::abs(listing.lateral_m - truth.x_m) <= 0.05 && std::abs(listing.heading_rad) <= 1 * kDeg) {
      ++right;
      ASSERT_TRUE(e.ok) << "y " << truth.y_m << ": " << e.error;
      EXPECT_EQ(e.lateral_m, listing.lateral_m);
      EXPECT_NEAR((e.right.ceiling_x_over_h - e.left.ceiling_x_over_h) * e.ceiling_above_camera_m, 0.91,
                  0.05);
    } else {
      ++wrong;
      EXPECT_FALSE(e.ok) << "y " << truth.y_m << ": lateral " << e.lateral_m;
    }
  }
  std::printf("at the centre the listing answered %d right and %d wrong of 40\n", right, wrong);
  EXPECT_GT(right, 0);
}

}  // namespace
}  // namespace aumer::vision
