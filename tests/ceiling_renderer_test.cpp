// The simulated camera's renderer (CeilingRenderer: one ray per pixel, analytic coverage of the footprint)
// against the reference renderer (render_ceiling: 4 × 4 rays per pixel): the images agree, and the estimator
// gives the same pose from either.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <opencv2/core.hpp>
#include <vector>

#include "core/sim/ceiling_renderer.h"
#include "core/vision/ceiling_estimator.h"

namespace aumer::sim {
namespace {

constexpr double kDeg = M_PI / 180.0;

// Poses across the corridor, turned either way, along a stretch with panels, tees and door frames in view;
// a third of them with the camera rolled on its mount (±4°).
std::vector<CameraPoseInWorld> poses() {
  std::vector<CameraPoseInWorld> out;
  for (int i = 0; i < 12; ++i) {
    CameraPoseInWorld pose;
    pose.x_m = -0.3 + 0.6 * (i % 4) / 3.0;
    pose.y_m = 0.37 * i;
    pose.yaw_rad = (-8.0 + 16.0 * ((i * 5) % 12) / 11.0) * kDeg;
    pose.roll_rad = (i % 3 == 2 ? (i % 2 ? 4.0 : -4.0) : 0.0) * kDeg;
    out.push_back(pose);
  }
  return out;
}

struct Difference {
  double mean_abs, p99_abs, over_32_fraction;
};

Difference difference(const cv::Mat& a, const cv::Mat& b) {
  cv::Mat d;
  cv::absdiff(a, b, d);
  std::vector<uchar> values(d.begin<uchar>(), d.end<uchar>());
  std::sort(values.begin(), values.end());
  const double over = double(std::count_if(values.begin(), values.end(), [](uchar v) { return v > 32; }));
  return {cv::mean(d)[0], double(values[size_t(0.99 * (values.size() - 1))]), over / values.size()};
}

TEST(CeilingRenderer, AgreesWithTheReferenceRendererPixelByPixel) {
  // GIVEN the corridor scene and the thesis camera, without noise (so only the geometry differs)
  const vision::CameraIntrinsics camera;
  const CeilingScene scene = CeilingScene::corridor();
  CeilingRenderer fast(camera, scene);
  double worst_mean = 0, worst_p99 = 0, worst_over = 0;
  for (const CameraPoseInWorld& pose : poses()) {
    // WHEN both render the same pose
    const cv::Mat reference = render_ceiling(camera, pose, scene, SensorEffects::clean());
    const cv::Mat image = fast.render(pose, SensorEffects::clean());
    // THEN the images differ by a few gray levels on average, and only edge pixels differ by much (the
    // reference's 16 samples quantise coverage to sixteenths; the footprint box is an approximation)
    const Difference d = difference(reference, image);
    worst_mean = std::max(worst_mean, d.mean_abs);
    worst_p99 = std::max(worst_p99, d.p99_abs);
    worst_over = std::max(worst_over, d.over_32_fraction);
  }
  std::printf(
      "fast vs reference renderer, worst of %zu poses: mean |diff| %.2f, 99th percentile %.0f, "
      "pixels off by > 32: %.3f %%\n",
      poses().size(), worst_mean, worst_p99, 100 * worst_over);
  EXPECT_LT(worst_mean, 2.0);
  EXPECT_LE(worst_p99, 24.0);
  EXPECT_LT(worst_over, 0.005);
}

TEST(CeilingRenderer, TheEstimatorGivesTheSamePoseFromEitherRenderer) {
  // GIVEN the realistic camera's effects with the same seed on both renders
  vision::EstimatorSettings settings;
  const CeilingScene scene = CeilingScene::corridor();
  CeilingRenderer fast(settings.camera, scene);
  vision::CeilingEstimator estimator(settings);
  int both = 0;
  double worst_heading_deg = 0, worst_lateral_m = 0;
  for (const CameraPoseInWorld& pose : poses()) {
    SensorEffects effects = SensorEffects::realistic();
    effects.seed = 7;
    const vision::PoseEstimate a = estimator.estimate(render_ceiling(settings.camera, pose, scene, effects));
    const vision::PoseEstimate b = estimator.estimate(fast.render(pose, effects));
    // THEN a pose is found from one image exactly when it is from the other, and the two poses agree
    ASSERT_EQ(a.ok, b.ok) << "pose x " << pose.x_m << " yaw " << pose.yaw_rad / kDeg << ": " << a.error
                          << " / " << b.error;
    if (!a.ok) continue;
    ++both;
    worst_heading_deg = std::max(worst_heading_deg, std::abs(a.heading_rad - b.heading_rad) / kDeg);
    worst_lateral_m = std::max(worst_lateral_m, std::abs(a.lateral_m - b.lateral_m));
  }
  std::printf(
      "estimates from both renderers: %d of %zu poses, worst heading difference %.3f deg, lateral "
      "%.1f mm\n",
      both, poses().size(), worst_heading_deg, 1e3 * worst_lateral_m);
  EXPECT_GE(both, 10);
  EXPECT_LT(worst_heading_deg, 0.2);
  EXPECT_LT(worst_lateral_m, 0.01);
}

TEST(SensorEffects, TheSimulatedCamerasWaysMatchTheReferenceOnesButTheNoise) {
  // GIVEN a radiance image with lights (bloom), and effects with every gain term, a blur and no noise
  const vision::CameraIntrinsics camera;
  cv::Mat radiance(camera.height, camera.width, CV_32F);
  cv::RNG rng(3);
  rng.fill(radiance, cv::RNG::UNIFORM, 20.0, 240.0);
  radiance(cv::Rect(100, 60, 40, 30)) = 330.0f;
  SensorEffects effects = SensorEffects::realistic();
  effects.noise_sigma = 0;
  effects.exposure = 1.2;
  effects.gradient_per_width = 0.2;
  effects.gain_offset = 4;
  // WHEN the simulated camera's effects (its gain row by row, the blur cut at ±2.5 σ) and the reference's are
  // applied
  EffectsScratch reference_scratch, simulated_scratch;
  simulated_scratch.simulated_camera = true;
  cv::Mat a = radiance.clone(), b = radiance.clone();
  const cv::Mat reference = apply_sensor_effects(a, camera, effects, reference_scratch);
  const cv::Mat simulated = apply_sensor_effects(b, camera, effects, simulated_scratch);
  // THEN they differ by at most one gray level (rounding)
  cv::Mat difference_image;
  cv::absdiff(reference, simulated, difference_image);
  double worst = 0;
  cv::minMaxLoc(difference_image, nullptr, &worst);
  EXPECT_LE(worst, 1.0);
  // AND with all-neutral effects the simulated camera leaves the radiance as it is (the clean looks)
  cv::Mat c = radiance.clone();
  const cv::Mat neutral = apply_sensor_effects(c, camera, SensorEffects::clean(), simulated_scratch);
  cv::Mat expected;
  radiance.convertTo(expected, CV_8U);
  EXPECT_EQ(cv::countNonZero(neutral != expected), 0);
}

TEST(SensorEffects, TheSimulatedCamerasNoiseIsGaussianWhiteAndReproducibleBySeed) {
  // GIVEN a flat mid-gray radiance and the simulated camera's noise of σ = 3 gray levels
  const vision::CameraIntrinsics camera;
  const cv::Mat flat(camera.height, camera.width, CV_32F, cv::Scalar(128.0));
  SensorEffects effects = SensorEffects::clean();
  effects.noise_sigma = 3.0;
  EffectsScratch scratch;
  scratch.simulated_camera = true;
  auto noise_of = [&](std::uint64_t seed) {
    effects.seed = seed;
    cv::Mat radiance = flat.clone(), noise;
    apply_sensor_effects(radiance, camera, effects, scratch).convertTo(noise, CV_32F, 1.0, -128.0);
    return noise;
  };
  // WHEN frames are made with seeds 1, 1 again and 2
  const cv::Mat first = noise_of(1), again = noise_of(1), second = noise_of(2);
  // THEN one seed gives the same frame, another a different one
  EXPECT_EQ(cv::countNonZero(first != again), 0);
  EXPECT_GT(cv::countNonZero(first != second), first.total() / 2);
  // AND the noise has mean 0 and σ 3 (plus the rounding's 1/12), is white along rows and columns, and the two
  // frames' noise is uncorrelated
  cv::Scalar mean, stddev;
  cv::meanStdDev(first, mean, stddev);
  EXPECT_NEAR(mean[0], 0.0, 0.05);
  EXPECT_NEAR(stddev[0], std::sqrt(9.0 + 1.0 / 12.0), 0.05);
  auto correlation = [](const cv::Mat& p, const cv::Mat& q) {
    return cv::mean(p.mul(q))[0] / std::sqrt(cv::mean(p.mul(p))[0] * cv::mean(q.mul(q))[0]);
  };
  const int w = first.cols, h = first.rows;
  EXPECT_LT(std::abs(correlation(first(cv::Rect(0, 0, w - 1, h)), first(cv::Rect(1, 0, w - 1, h)))), 0.02);
  EXPECT_LT(std::abs(correlation(first(cv::Rect(0, 0, w, h - 1)), first(cv::Rect(0, 1, w, h - 1)))), 0.02);
  EXPECT_LT(std::abs(correlation(first, second)), 0.02);
}

}  // namespace
}  // namespace aumer::sim
