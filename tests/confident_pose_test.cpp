// Never a confident wrong pose (issue 15): round trips of the default estimator over poses where a corridor
// wall is in view, where only one main runner is in view, and scenes with confusing parallel lines. The
// oracle: no answer is off by more than 1° or 50 mm; every clean frame with both runners in view is
// answered; with one runner in view there is no lateral position.
#include <gtest/gtest.h>

#include <Eigen/Dense>

#include <cmath>
#include <cstdio>

#include "core/sim/ceiling_renderer.h"
#include "core/vision/ceiling_estimator.h"
#include "core/vision/roll_check.h"

namespace aumer::vision {
namespace {

constexpr double kDeg = M_PI / 180.0;

// How many pixels of the runner at world X = runner_x_m lie in the image (sampled along the runner ahead of
// the camera, 1 cm steps up to 30 m), with a margin of `margin_px` from the border.
int visible_runner_px(const CameraIntrinsics& camera, const CameraPoseInWorld& pose, double runner_x_m,
                      double ceiling_m, double margin_px = 4.0) {
  const Eigen::Matrix3d camera_in_world =
      camera_rotation_in_world(pose.yaw_rad, pose.elevation_rad, pose.roll_rad);
  Eigen::Vector2d first{NAN, NAN}, last{NAN, NAN};
  for (double ahead_m = -3.0; ahead_m < 30.0; ahead_m += 0.01) {
    const Eigen::Vector3d p_world(runner_x_m - pose.x_m, ahead_m, ceiling_m);
    const Eigen::Vector3d p_camera = camera_in_world.transpose() * p_world;
    if (p_camera.z() <= 0.05) continue;
    const Eigen::Vector2d px = camera.normalized_to_pixel(p_camera.head<2>() / p_camera.z());
    if (px.x() < margin_px || px.y() < margin_px || px.x() > camera.width - 1 - margin_px ||
        px.y() > camera.height - 1 - margin_px)
      continue;
    if (std::isnan(first.x())) first = px;
    last = px;
  }
  return std::isnan(first.x()) ? 0 : int((last - first).norm());
}

struct Tally {
  int frames = 0, both_visible = 0, both_answered = 0, one_visible = 0, one_lateral = 0, wrong = 0;
};

// Renders one pose, estimates it (around `prior` when given) and checks the oracle; returns the estimate.
PoseEstimate check_pose(CeilingEstimator& estimator, sim::CeilingRenderer& renderer,
                        const sim::SensorEffects& effects, const VehiclePose& truth, double elevation_rad,
                        const char* label, Tally& tally, const TrackingPrior* prior = nullptr) {
  const EstimatorSettings& settings = estimator.settings();
  CameraMount mount = settings.mount;
  mount.elevation_rad = elevation_rad;
  const CameraPoseInWorld pose = camera_in_world(truth, mount);
  const cv::Mat image = renderer.render(pose, effects);
  const sim::CeilingScene& scene = renderer.scene();
  const double h = scene.ceiling_above_camera_m, half = 0.5 * scene.runner_spacing_m;
  const int left_px = visible_runner_px(settings.camera, pose, -half, h);
  const int right_px = visible_runner_px(settings.camera, pose, half, h);
  const bool both = left_px >= 80 && right_px >= 80;
  const bool one = !both && (left_px >= 80 || right_px >= 80);
  const PoseEstimate e = estimator.estimate(image, prior);
  ++tally.frames;
  tally.both_visible += both;
  tally.one_visible += one;
  if (!e.ok) {
    if (one && getenv("AUMER_TEST_VERBOSE")) std::printf("  one runner: %s\n", e.error.c_str());
    if (both) {
      ADD_FAILURE() << label << ": both runners in view (" << left_px << ", " << right_px
                    << " px) at heading " << truth.heading_rad / kDeg << "°, lateral " << truth.x_m
                    << " m, but no answer: " << e.error;
    }
    return e;
  }
  // With one runner in view (the other under 20 px of the image, to its very border), there is no lateral
  // position to give.
  if (std::min(visible_runner_px(settings.camera, pose, -half, h, 0.0),
               visible_runner_px(settings.camera, pose, half, h, 0.0)) < 20) {
    ++tally.one_lateral;
    ADD_FAILURE() << label << ": a lateral position with one runner in view (" << left_px << ", " << right_px
                  << " px) at heading " << truth.heading_rad / kDeg << "°, lateral " << truth.x_m << " m";
  }
  EXPECT_GE(e.confidence, estimator.settings().min_confidence);
  const double heading_error_deg = std::abs(e.heading_rad - truth.heading_rad) / kDeg;
  const double lateral_error_m = std::abs(e.lateral_m - truth.x_m);
  if (both) ++tally.both_answered;
  if (heading_error_deg > 1.0 || lateral_error_m > 0.05) {
    ++tally.wrong;
    ADD_FAILURE() << label << ": a wrong pose at heading " << truth.heading_rad / kDeg << "°, lateral "
                  << truth.x_m << " m (runners in view " << left_px << ", " << right_px
                  << " px): answered heading " << e.heading_rad / kDeg << "°, lateral " << e.lateral_m
                  << " m, ceiling " << e.ceiling_above_camera_m << " m";
  }
  return e;
}

void scan(const char* label, const sim::CeilingScene& scene, const sim::SensorEffects& effects_base,
          Tally& tally, double mount_roll_deg = 0.0) {
  EstimatorSettings settings;
  settings.mount.roll_rad = mount_roll_deg * kDeg;
  CeilingEstimator estimator(settings);
  // The simulated camera's renderer (its agreement with the reference renderer is ceiling_renderer_test's).
  sim::CeilingRenderer renderer(settings.camera, scene);
  sim::SensorEffects effects = effects_base;
  int k = 0;
  for (double heading_deg = -20; heading_deg <= 20.01; heading_deg += 4) {
    for (double lateral_m = -0.7; lateral_m <= 0.701; lateral_m += 0.1) {
      effects.seed = 1000 + k;
      const double y_m = 0.37 * k;  // doors, panels and tees pass through the view
      ++k;
      check_pose(estimator, renderer, effects, {lateral_m, y_m, heading_deg * kDeg},
                 settings.mount.elevation_rad, label, tally);
    }
  }
  std::printf("%s: %d frames, both runners in view %d (answered %d), one runner %d, wrong %d\n", label,
              tally.frames, tally.both_visible, tally.both_answered, tally.one_visible, tally.wrong);
  // The grid covers both kinds of frame: the oracle above is not checked on an empty set.
  EXPECT_GE(tally.both_visible, 100);
  EXPECT_GE(tally.one_visible, 20);
}

TEST(ConfidentPose, CorridorWithWallsAndDoorsInView) {
  Tally tally;
  scan("corridor, clean camera", sim::CeilingScene::corridor(), sim::SensorEffects::clean(), tally);
  Tally realistic;
  scan("corridor, realistic camera", sim::CeilingScene::corridor(), sim::SensorEffects::realistic(),
       realistic);
}

// A camera rolled on its mount (mount.roll_deg): told the roll, the estimator takes it out, and the oracle
// holds; not told, the same frames give wrong poses (so the first half is not passed by a renderer that
// ignores the roll).
TEST(ConfidentPose, AMountRollSetInTheConfigIsTakenOut) {
  constexpr double kRollDeg = 3.0;
  Tally tally;
  scan("corridor, realistic camera, rolled 3°, told", sim::CeilingScene::corridor(),
       sim::SensorEffects::realistic(), tally, kRollDeg);

  EstimatorSettings told, not_told;
  told.mount.roll_rad = kRollDeg * kDeg;
  CeilingEstimator estimator(not_told);
  sim::CeilingRenderer renderer(told.camera, sim::CeilingScene::corridor());
  sim::SensorEffects effects = sim::SensorEffects::realistic();
  int answered = 0, wrong = 0;
  for (int k = 0; k < 20; ++k) {
    effects.seed = 2000 + k;
    const VehiclePose truth{-0.2 + 0.02 * k, 0.37 * k, (-6.0 + 0.6 * k) * kDeg};
    const PoseEstimate e = estimator.estimate(renderer.render(camera_in_world(truth, told.mount), effects));
    if (!e.ok) continue;
    ++answered;
    wrong +=
        std::abs(e.heading_rad - truth.heading_rad) > 1.0 * kDeg || std::abs(e.lateral_m - truth.x_m) > 0.05;
  }
  std::printf("rolled 3°, not told: %d of 20 answered, %d of them wrong\n", answered, wrong);
  EXPECT_GE(wrong, 10);
}

// Measured from the cross tees (CeilingEstimator::estimate's measure_roll): a roll the config does not know
// is found and the frame refused, and a level camera's frames are all answered, the roll measured near zero.
TEST(ConfidentPose, TheCrossTeesMeasureARollTheConfigDoesNotKnow) {
  sim::SensorEffects effects = sim::SensorEffects::realistic();
  for (const double roll_deg : {0.0, 3.0, -2.0}) {
    EstimatorSettings truth, settings;
    truth.mount.roll_rad = roll_deg * kDeg;
    CeilingEstimator estimator(settings);
    sim::CeilingRenderer renderer(truth.camera, sim::CeilingScene::corridor());
    int measured = 0, answered = 0, wrong = 0;
    double worst_deg = 0;
    for (int k = 0; k < 20; ++k) {
      effects.seed = 3000 + k;
      const VehiclePose pose{-0.2 + 0.02 * k, 0.37 * k, (-6.0 + 0.6 * k) * kDeg};
      const PoseEstimate e =
          estimator.estimate(renderer.render(camera_in_world(pose, truth.mount), effects), nullptr, true);
      if (std::isfinite(e.roll_offset_rad)) {
        ++measured;
        worst_deg = std::max(worst_deg, std::abs(e.roll_offset_rad / kDeg - roll_deg));
      }
      if (!e.ok) {
        EXPECT_NE(roll_deg, 0.0) << "a level camera's frame refused: " << e.error;
        EXPECT_NE(e.error.find("mount.roll_deg"), std::string::npos) << e.error;
        continue;
      }
      ++answered;
      wrong +=
          std::abs(e.heading_rad - pose.heading_rad) > 1.0 * kDeg || std::abs(e.lateral_m - pose.x_m) > 0.05;
    }
    std::printf("rolled %+.0f°, measured: %d of 20 measured, worst %.2f° off; %d answered, %d wrong\n",
                roll_deg, measured, worst_deg, answered, wrong);
    EXPECT_GE(measured, 18);
    EXPECT_LT(worst_deg, 0.6);  // measured: 0.40° at 0°, 0.22° at 3°, 0.32° at −2°
    EXPECT_EQ(answered, roll_deg == 0.0 ? 20 : 0);
    EXPECT_EQ(wrong, 0);
  }
  // A ceiling without cross tees: the roll cannot be checked, and a frame asked to check it is no answer
  // unless the config says there are none (then it is answered unchecked)
  sim::CeilingScene no_tees = sim::CeilingScene::corridor();
  no_tees.cross_tee_spacing_m = 0.0;
  sim::CeilingRenderer renderer(EstimatorSettings{}.camera, no_tees);
  const cv::Mat image =
      renderer.render(camera_in_world({0.05, 1.0, 2.0 * kDeg}, EstimatorSettings{}.mount), effects);
  CeilingEstimator expects_tees{EstimatorSettings{}};
  const PoseEstimate unchecked = expects_tees.estimate(image, nullptr, true);
  EXPECT_FALSE(unchecked.ok);
  EXPECT_EQ(
      unchecked.error.rfind("the mount's roll could not be checked: no clear cross tees 0.61 m apart", 0), 0u)
      << unchecked.error;
  EXPECT_TRUE(expects_tees.estimate(image).ok) << "without the check the frame is answered";
  EstimatorSettings none_configured;
  none_configured.ceiling.cross_tee_spacing_m = 0.0;
  CeilingEstimator told_none(none_configured);
  const PoseEstimate answered = told_none.estimate(image, nullptr, true);
  EXPECT_TRUE(answered.ok) << answered.error;
  EXPECT_TRUE(std::isnan(answered.roll_offset_rad));
}

// Runners under a ceiling higher than configured: no pair at the nominal spacing, and the refusal says what
// the two continuous lines imply (it said "one main runner in view", both in view).
TEST(ConfidentPose, RunnersUnderAnotherCeilingAreNamedSo) {
  sim::CeilingScene higher = sim::CeilingScene::corridor();
  higher.ceiling_above_camera_m = 2.4;
  EstimatorSettings settings;
  CeilingEstimator estimator(settings);
  sim::CeilingRenderer renderer(settings.camera, higher);
  sim::SensorEffects effects = sim::SensorEffects::realistic();
  int named = 0;
  for (int k = 0; k < 10; ++k) {
    effects.seed = 4000 + k;
    const PoseEstimate e = estimator.estimate(renderer.render(
        camera_in_world({-0.1 + 0.02 * k, 0.37 * k, (-4.0 + 0.8 * k) * kDeg}, settings.mount), effects));
    EXPECT_FALSE(e.ok) << "a pose under a ceiling 20 % higher than configured";
    if (e.error.rfind(
            "no runner pair at the configured spacing: the nearest pair of continuous lines implies a "
            "ceiling about 2.",
            0) == 0)
      ++named;
    else
      std::printf("  %s\n", e.error.c_str());
  }
  std::printf("ceiling 2.4 m against 2.006 m: %d of 10 refusals name the ceiling the runners imply\n", named);
  EXPECT_GE(named, 7);
}

// A wider corridor, 2.78 m: each wall–ceiling edge lies one runner spacing (0.935 m) beyond a runner, so a
// runner and the edge's shaded strip pair at the right spacing. Before the ridge test (tile on both sides of
// a runner, not a wall) this scene gave 56 wrong poses of 135 answers.
TEST(ConfidentPose, WallCeilingEdgeOneSpacingBeyondARunner) {
  sim::CeilingScene scene = sim::CeilingScene::corridor();
  scene.corridor_width_m = 2.78;
  Tally tally;
  scan("a 2.78 m corridor", scene, sim::SensorEffects::realistic(), tally);
}

// Tracking through that corridor: 400 frames, 5 cm apart, weaving ±0.4 m with the heading along the path,
// each frame searched around the previous answer moved by the true motion (the odometry). The tracker must
// not lock onto the wall–ceiling edge (it kept a wrong pair for 79 frames at a time before).
TEST(ConfidentPose, TrackingDoesNotLockOntoAWallCeilingEdge) {
  sim::CeilingScene scene = sim::CeilingScene::corridor();
  scene.corridor_width_m = 2.75;
  EstimatorSettings settings;
  CeilingEstimator estimator(settings);
  sim::CeilingRenderer renderer(settings.camera, scene);
  sim::SensorEffects effects = sim::SensorEffects::realistic();
  Tally tally;
  PoseEstimate previous;  // the last answer (previous.ok false: none to track from)
  VehiclePose previous_truth;
  int tracked = 0;
  for (int i = 0; i < 400; ++i) {
    const double y_m = 0.05 * i, phase = 2 * M_PI * y_m / 8.0;
    const VehiclePose truth{0.4 * std::sin(phase), y_m, -std::atan(0.4 * 2 * M_PI / 8.0 * std::cos(phase))};
    effects.seed = 5000 + i;
    TrackingPrior prior;
    if (previous.ok) {
      const CameraPoseInWorld now = camera_in_world(truth, settings.mount),
                              before = camera_in_world(previous_truth, settings.mount);
      prior = previous.predict(now.yaw_rad - before.yaw_rad, now.x_m - before.x_m, settings.ceiling);
    }
    const PoseEstimate e = check_pose(estimator, renderer, effects, truth, settings.mount.elevation_rad,
                                      "tracking in a 2.75 m corridor", tally, previous.ok ? &prior : nullptr);
    tracked += e.ok && e.tracked;
    previous = e;
    if (e.ok) previous_truth = truth;
  }
  std::printf(
      "tracking in a 2.75 m corridor: %d frames, both runners in view %d (answered %d), %d tracked, wrong "
      "%d\n",
      tally.frames, tally.both_visible, tally.both_answered, tracked, tally.wrong);
  EXPECT_GE(tally.both_visible, 300);
  EXPECT_GE(tracked, 250);
}

TEST(ConfidentPose, ConfusingParallelLines) {
  sim::CeilingScene scene = sim::CeilingScene::corridor();
  scene.extra_parallel_lines_x_m = {-0.75, -0.25, 0.25, 0.75};  // dark tile seams parallel to the runners
  scene.extra_line_gray = 60;
  scene.extra_line_width_m = 0.012;
  scene.rects.push_back({-0.12, 0.12, -5, 60, 35.0});  // a dark cable tray between the runners
  Tally tally;
  scan("seams and a cable tray", scene, sim::SensorEffects::realistic(), tally);
}

// The engine judges the mount's roll by medians of the cross tees' readings (vision::RollCheck), by hand: of
// the last five places (10 cm apart here), a place's reading the median of its last five frames, and of the
// frames where the camera stands; refusing beyond 1° and until back within 0.8°.
TEST(RollCheck, TheMedianOfTheLastFivePlacesIsJudgedFromThreeOn) {
  RollCheck check;
  const double deg = M_PI / 180.0;
  double y_m = 0;
  const auto at_next_place = [&](double reading_deg) { check.add(reading_deg * deg, 0.0, y_m += 0.1); };
  at_next_place(2.0);
  check.add(NAN, 0.0, y_m += 0.1);  // not measured: ignored
  at_next_place(2.0);
  EXPECT_EQ(check.places(), 2u);
  EXPECT_FALSE(check.median_rad()) << "two places give no median";
  EXPECT_FALSE(check.here_median_rad()) << "one frame here gives none";
  EXPECT_FALSE(check.refuses(1.0 * deg));
  at_next_place(0.1);
  EXPECT_NEAR(*check.median_rad(), 2.0 * deg, 1e-12);  // {0.1, 2, 2}
  EXPECT_TRUE(check.refuses(1.0 * deg));
  EXPECT_TRUE(check.judged_by_places());
  EXPECT_NEAR(check.judged_rad(), 2.0 * deg, 1e-12);
  at_next_place(-0.2);
  EXPECT_NEAR(*check.median_rad(), 0.5 * (0.1 + 2.0) * deg, 1e-12);  // {-0.2, 0.1, 2, 2}: the middle two
  EXPECT_TRUE(check.refuses(1.0 * deg)) << "1.05° is not back within 0.8°";
  at_next_place(0.3);
  EXPECT_NEAR(*check.median_rad(), 0.3 * deg, 1e-12);  // {-0.2, 0.1, 0.3, 2, 2}
  EXPECT_FALSE(check.refuses(1.0 * deg));
  at_next_place(-3.0);  // the first 2° leaves: {-3, -0.2, 0.1, 0.3, 2}
  EXPECT_EQ(check.places(), 5u);
  EXPECT_NEAR(*check.median_rad(), 0.1 * deg, 1e-12);
  at_next_place(-3.0);  // the second 2° leaves: {-3, -3, -0.2, 0.1, 0.3}
  at_next_place(-3.0);  // the 0.1° leaves: {-3, -3, -3, -0.2, 0.3}
  EXPECT_NEAR(*check.median_rad(), -3.0 * deg, 1e-12);
  EXPECT_TRUE(check.refuses(1.0 * deg));
  // Standing still, the frames are one place's: its reading is their median, however many there are.
  y_m += 0.1;
  for (int i = 0; i < 20; ++i)
    check.add(0.0, 0.0, y_m + 0.001 * i);
  EXPECT_EQ(check.places(), 5u);
  EXPECT_NEAR(*check.median_rad(), -3.0 * deg, 1e-12) << "{0.3, -3, -3, -3, 0}: one place, counted once";
  EXPECT_TRUE(check.refuses(1.0 * deg));
  at_next_place(0.0);
  at_next_place(0.0);  // {-3, -3, 0, 0, 0}
  EXPECT_NEAR(*check.median_rad(), 0.0, 1e-12);
  EXPECT_FALSE(check.refuses(1.0 * deg));
  check.clear();
  EXPECT_EQ(check.places(), 0u);
}

// A robot standing at its start has one place: the median of its frames there is judged, so a frame that
// reads under the limit by its noise alone does not pass a camera whose others read over it.
TEST(RollCheck, WhereTheCameraStandsTheMedianOfItsFramesIsJudged) {
  RollCheck check;
  const double deg = M_PI / 180.0;
  check.add(1.09 * deg, 0, 0);
  check.add(1.03 * deg, 0, 0.001);
  EXPECT_FALSE(check.refuses(1.0 * deg)) << "two frames give no median";
  check.add(0.97 * deg, 0, 0.002);
  EXPECT_EQ(check.places(), 1u);
  EXPECT_NEAR(*check.here_median_rad(), 1.03 * deg, 1e-12);
  EXPECT_TRUE(check.refuses(1.0 * deg));
  EXPECT_FALSE(check.judged_by_places());
  EXPECT_NEAR(check.judged_rad(), 1.03 * deg, 1e-12);
  check.add(0.5 * deg, 0, 0.003);
  check.add(0.5 * deg, 0, 0.004);  // {1.09, 1.03, 0.97, 0.5, 0.5}
  EXPECT_TRUE(check.refuses(1.0 * deg)) << "0.97° is not back within 0.8°";
  for (int i = 0; i < 3; ++i)
    check.add(0.5 * deg, 0, 0.005);  // the last five frames: all 0.5°
  EXPECT_FALSE(check.refuses(1.0 * deg));
}

// A refusal is not cleared by a lack of evidence (review: a refused camera moved to a new place had neither
// median, and the refusal lapsed with "back within 0.80° (+0.00°)"); after a long loss the older places are
// forgotten, so a camera set straight on a standing robot is judged by its frames there.
TEST(RollCheck, ARefusalLastsUntilAMedianClearsIt) {
  RollCheck check;
  const double deg = M_PI / 180.0;
  for (int i = 0; i < 3; ++i)
    check.add(3.0 * deg, 0, 0);
  ASSERT_TRUE(check.refuses(1.0 * deg));  // here: {3, 3, 3}
  check.add(0.2 * deg, 0, 0.1);           // a new place, one frame: no median of places or frames here
  EXPECT_TRUE(check.refuses(1.0 * deg));
  for (int i = 0; i < 4; ++i)
    check.add(3.0 * deg, 0, 0.2 + 0.1 * i);  // five places: {3, 0.2, 3, 3, 3, …}
  for (int i = 0; i < 20; ++i)
    check.add(0.0, 0, 0.6);  // set straight, standing: the places' median stays 3°
  EXPECT_TRUE(check.refuses(1.0 * deg));
  EXPECT_TRUE(check.judged_by_places());
  check.forget_other_places();  // the engine, after 5 s without a pose
  EXPECT_EQ(check.places(), 1u);
  EXPECT_FALSE(check.refuses(1.0 * deg)) << "judged by the frames here: 0°";
  EXPECT_NEAR(check.judged_rad(), 0.0, 1e-12);
}

}  // namespace
}  // namespace aumer::vision
