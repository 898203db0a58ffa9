// Camera model and ceiling geometry against hand-computed values (thesis eqs. 5.3–5.5, 6.7, 6.20–6.25).
#include <gtest/gtest.h>

#include <Eigen/Dense>

#include <cmath>
#include <cstdint>

#include "core/vision/camera_model.h"
#include "core/vision/gray8.h"

namespace aumer::vision {
namespace {

constexpr double kDeg = M_PI / 180.0;

TEST(CameraModel, VanishingPointOfTheThesisRigLiesBelowTheImage) {
  // GIVEN the rig looking 27.9° up and straight down the corridor
  const CameraIntrinsics camera;
  const Eigen::Vector2d vp = runner_vanishing_point(0.0, 27.9 * kDeg);
  // THEN eq. 6.21: v = v0 + α_v·cot ψ = 119.05 + 400.35·tan 27.9° = 331.02 px, and u = u0
  const Eigen::Vector2d px = camera.normalized_to_ideal_pixel(vp);
  EXPECT_NEAR(px.x(), 181.35, 1e-9);
  EXPECT_NEAR(px.y(), 119.05 + 400.35 * 0.529473, 1e-3);
}

TEST(CameraModel, YawMovesTheVanishingPointAlongTheHorizonRow) {
  // eq. 6.20: u = u0 + α_u·tan θ / sin ψ, with sin ψ = cos(elevation)
  const Eigen::Vector2d vp = runner_vanishing_point(10 * kDeg, 30 * kDeg);
  EXPECT_NEAR(vp.x(), std::tan(10 * kDeg) / std::cos(30 * kDeg), 1e-12);
  EXPECT_NEAR(vp.y(), std::tan(30 * kDeg), 1e-12);
}

TEST(CameraModel, AnglesFromVanishingDirectionInvertTheProjection) {
  for (double yaw : {-35.0, -5.0, 0.0, 12.5, 40.0})
    for (double elevation : {5.0, 27.9, 60.0}) {
      const Eigen::Vector2d vp = runner_vanishing_point(yaw * kDeg, elevation * kDeg);
      const CameraAngles angles = camera_angles_from_vanishing_direction({vp.x(), vp.y(), 1.0});
      EXPECT_NEAR(angles.yaw_rad, yaw * kDeg, 1e-12);
      EXPECT_NEAR(angles.elevation_rad, elevation * kDeg, 1e-12);
      // The sign of a vanishing direction is free: the negated direction gives the same angles.
      const CameraAngles flipped = camera_angles_from_vanishing_direction({-vp.x(), -vp.y(), -1.0});
      EXPECT_NEAR(flipped.yaw_rad, yaw * kDeg, 1e-12);
    }
}

TEST(CameraModel, RotationPutsTheOpticalAxisAtItsElevationAndYaw) {
  const Eigen::Matrix3d R = camera_rotation_in_world(20 * kDeg, 27.9 * kDeg);
  EXPECT_NEAR((R.transpose() * R - Eigen::Matrix3d::Identity()).norm(), 0.0, 1e-12);
  EXPECT_NEAR(R.determinant(), 1.0, 1e-12);
  const Eigen::Vector3d optical = R.col(2);
  // Yaw is counter-clockwise seen from above: the axis swings towards −X.
  EXPECT_NEAR(optical.x(), -std::sin(20 * kDeg) * std::cos(27.9 * kDeg), 1e-12);
  EXPECT_NEAR(optical.y(), std::cos(20 * kDeg) * std::cos(27.9 * kDeg), 1e-12);
  EXPECT_NEAR(optical.z(), std::sin(27.9 * kDeg), 1e-12);
  // Zero roll: the camera x axis stays horizontal, and image "down" points down.
  EXPECT_NEAR(R.col(0).z(), 0.0, 1e-12);
  EXPECT_LT(R.col(1).z(), 0.0);
}

TEST(CameraModel, RollTurnsTheCameraAboutItsOpticalAxis) {
  // GIVEN a level camera looking along Y_w (yaw 0, elevation 0), rolled 90° on its mount
  const Eigen::Matrix3d level = camera_rotation_in_world(0.0, 0.0);
  const Eigen::Matrix3d rolled = camera_rotation_in_world(0.0, 0.0, M_PI / 2);
  // THEN its optical axis is unchanged and its x axis (image right) points where y did: down (−Z_w)
  EXPECT_NEAR((rolled.col(2) - level.col(2)).norm(), 0.0, 1e-12);
  EXPECT_NEAR((rolled.col(0) - Eigen::Vector3d(0, 0, -1)).norm(), 0.0, 1e-12);
  // AND a point ahead and above the axis, in the upper half of the level camera's image, is at its left:
  // the scene turns counter-clockwise in the image
  const Eigen::Vector3d point(0.0, 2.0, 1.0);
  const Eigen::Vector3d in_level = level.transpose() * point, in_rolled = rolled.transpose() * point;
  EXPECT_NEAR(in_level.x() / in_level.z(), 0.0, 1e-12);
  EXPECT_NEAR(in_level.y() / in_level.z(), -0.5, 1e-12);
  EXPECT_NEAR(in_rolled.x() / in_rolled.z(), -0.5, 1e-12);
  EXPECT_NEAR(in_rolled.y() / in_rolled.z(), 0.0, 1e-12);
  // AND the level view of the rolled camera puts the point back where the level camera sees it, through the
  // lens and back
  CameraIntrinsics lens;
  lens.distortion = {-0.2, 0.05, 0.001, -0.002, 0.0};
  const LevelCamera view(lens, M_PI / 2);
  const Eigen::Vector2d pixel = lens.normalized_to_pixel(in_rolled.head<2>() / in_rolled.z());
  const Eigen::Vector2d back = view.pixel_to_normalized(pixel);
  EXPECT_NEAR(back.x(), 0.0, 1e-9);
  EXPECT_NEAR(back.y(), -0.5, 1e-9);
  EXPECT_NEAR((view.normalized_to_pixel(back) - pixel).norm(), 0.0, 1e-6);
  // AND a line through the point keeps it in the level frame: the rolled camera's y = 0 through it is the
  // level camera's vertical x = 0
  const Eigen::Vector3d vertical_in_rolled(0.0, 1.0, 0.0);  // y = 0
  const Eigen::Vector3d in_level_frame = view.level_line(vertical_in_rolled);
  EXPECT_NEAR(std::abs(in_level_frame.x()), 1.0, 1e-12);
  EXPECT_NEAR(in_level_frame.dot(Eigen::Vector3d(0.0, -0.5, 1.0)), 0.0, 1e-12);
}

TEST(CameraModel, DistortionRoundTrip) {
  CameraIntrinsics camera;
  camera.distortion = {-0.28, 0.09, 0.0008, -0.0005, 0.01};
  for (double u : {0.0, 60.5, 181.35, 319.0})
    for (double v : {0.0, 119.05, 239.0}) {
      const Eigen::Vector2d q = camera.pixel_to_normalized({u, v});
      const Eigen::Vector2d back = camera.normalized_to_pixel(q);
      EXPECT_NEAR(back.x(), u, 1e-9);
      EXPECT_NEAR(back.y(), v, 1e-9);
    }
  // Barrel distortion (k1 < 0) pulls an off-centre point towards the centre.
  const Eigen::Vector2d corner = camera.distort({0.4, 0.3});
  EXPECT_LT(corner.norm(), Eigen::Vector2d(0.4, 0.3).norm());
}

TEST(CameraModel, HalvingTheResolutionUsesThePixelCentreConvention) {
  // §7.2: calibrated at 640 × 480, used at 320 × 240. Pixel centres: u' + 0.5 = (u + 0.5)/2.
  CameraIntrinsics full;
  full.width = 640;
  full.height = 480;
  full.fx = full.fy = 800.7;
  full.cx = 363.2;
  full.cy = 238.6;
  const CameraIntrinsics half = full.scaled(0.5);
  EXPECT_EQ(half.width, 320);
  EXPECT_EQ(half.height, 240);
  EXPECT_DOUBLE_EQ(half.fx, 400.35);
  EXPECT_DOUBLE_EQ(half.cx, 181.35);
  EXPECT_DOUBLE_EQ(half.cy, 119.05);
}

// What the estimators read from any decoded image (vision::to_gray8), by hand.
TEST(Gray8, SixteenBitsAreReadAtTheBitsTheirPercentileUses) {
  // 12 bits: 0, 16, 32, … 4080 along a row, one hot pixel at 65535 (fewer than one in a thousand).
  cv::Mat twelve(40, 256, CV_16U);
  for (int r = 0; r < twelve.rows; ++r)
    for (int c = 0; c < twelve.cols; ++c)
      twelve.at<std::uint16_t>(r, c) = static_cast<std::uint16_t>(16 * c);
  twelve.at<std::uint16_t>(7, 9) = 65535;
  const cv::Mat from_twelve = to_gray8(twelve);
  ASSERT_EQ(from_twelve.type(), CV_8U);
  EXPECT_EQ(from_twelve.at<std::uint8_t>(0, 100), 100);  // 1600 >> 4
  EXPECT_EQ(from_twelve.at<std::uint8_t>(0, 255), 255);
  EXPECT_EQ(from_twelve.at<std::uint8_t>(7, 9), 255) << "the hot pixel saturates";
  // Full range: the high byte, as OpenCV's 8-bit read gives (v · 257 >> 8 = v).
  cv::Mat full(40, 256, CV_16U);
  for (int r = 0; r < full.rows; ++r)
    for (int c = 0; c < full.cols; ++c)
      full.at<std::uint16_t>(r, c) = static_cast<std::uint16_t>(257 * c);
  const cv::Mat from_full = to_gray8(full);
  for (int c : {0, 1, 127, 128, 200, 255})
    EXPECT_EQ(from_full.at<std::uint8_t>(3, c), c);
  // 8-bit values in a 16-bit file: as they are. All zero: all zero.
  EXPECT_EQ(to_gray8(cv::Mat(4, 4, CV_16U, cv::Scalar(200))).at<std::uint8_t>(2, 2), 200);
  EXPECT_EQ(cv::countNonZero(to_gray8(cv::Mat(4, 4, CV_16U, cv::Scalar(0)))), 0);
}

TEST(Gray8, ColourAndFloatAreGray) {
  EXPECT_TRUE(to_gray8(cv::Mat()).empty());
  const cv::Mat bgr(2, 2, CV_8UC3, cv::Scalar(255, 255, 255));
  EXPECT_EQ(to_gray8(bgr).type(), CV_8U);
  EXPECT_EQ(to_gray8(bgr).at<std::uint8_t>(1, 1), 255);
  const cv::Mat bgr16(2, 2, CV_16UC3, cv::Scalar(0, 4095, 0));  // 12-bit green: 0.587 · 4095 ≈ 2404
  EXPECT_EQ(to_gray8(bgr16).at<std::uint8_t>(0, 0), 2404 >> 4);
  const cv::Mat hdr(2, 2, CV_32FC3, cv::Scalar(0.5, 0.5, 0.5));  // 0–1 to 0–255
  EXPECT_EQ(to_gray8(hdr).at<std::uint8_t>(0, 1), 128);
  EXPECT_EQ(to_gray8(cv::Mat(2, 2, CV_32F, cv::Scalar(3.0))).at<std::uint8_t>(0, 0), 255) << "saturated";
}

}  // namespace
}  // namespace aumer::vision
