// Camera calibration (§5.7) and optics (§5.4): synthetic boards with known intrinsics, OpenCV's own sample
// photographs against its reference result, and the thesis' lens numbers.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <Eigen/Geometry>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>

#include "app/config/config.h"
#include "core/calib/calibration.h"
#include "core/calib/optics.h"
#include "core/sim/checkerboard_renderer.h"

namespace aumer::calib {
namespace {

vision::CameraIntrinsics reference_like_camera() {
  vision::CameraIntrinsics camera;
  camera.width = 640;
  camera.height = 480;
  camera.fx = 536.0;
  camera.fy = 536.0;
  camera.cx = 342.3;
  camera.cy = 235.6;
  camera.distortion = {-0.27, 0.05, 0.0018, -0.0003, 0.0};
  return camera;
}

std::vector<std::vector<cv::Point2f>> synthetic_views(const vision::CameraIntrinsics& camera,
                                                      const BoardSpec& board, int count) {
  std::vector<std::vector<cv::Point2f>> views;
  for (int i = 0; i < count; ++i) {
    sim::CheckerboardView view;
    const double tilt_x = 0.45 * std::sin(1.3 * i), tilt_y = 0.45 * std::cos(0.9 * i + 0.4),
                 spin = 0.3 * std::sin(2.1 * i);
    view.board_to_camera = (Eigen::AngleAxisd(tilt_x, Eigen::Vector3d::UnitX()) *
                            Eigen::AngleAxisd(tilt_y, Eigen::Vector3d::UnitY()) *
                            Eigen::AngleAxisd(spin, Eigen::Vector3d::UnitZ()))
                               .toRotationMatrix();
    // Centre the board roughly on the optical axis, 0.35–0.5 m away, shifted to cover the corners.
    const Eigen::Vector3d centre_offset =
        view.board_to_camera * Eigen::Vector3d(0.5 * (board.inner_corners.width - 1) * board.square_m,
                                               0.5 * (board.inner_corners.height - 1) * board.square_m, 0);
    view.board_origin_in_camera_m =
        Eigen::Vector3d(0.07 * std::sin(2.7 * i), 0.05 * std::cos(1.9 * i), 0.35 + 0.03 * (i % 5)) -
        centre_offset;
    const cv::Mat image =
        sim::render_checkerboard(camera, board.inner_corners.width, board.inner_corners.height,
                                 board.square_m, view, 0.7, 2.0, 10 + i);
    if (auto corners = find_board_corners(image, board)) views.push_back(*corners);
  }
  return views;
}

TEST(Calibration, RecoversKnownIntrinsicsAndDistortionFromSyntheticBoards) {
  // GIVEN 12 rendered views of a 9 × 6, 25 mm board through a lens with OpenCV-sample-like distortion
  const vision::CameraIntrinsics truth = reference_like_camera();
  const BoardSpec board;
  const auto views = synthetic_views(truth, board, 12);
  ASSERT_GE(views.size(), 10u);
  // WHEN calibrated with k1 k2 p1 p2 (trial 2)
  const CalibrationResult result = calibrate_camera(views, {640, 480}, board, CalibrationModel::kTrial2);
  // THEN the parameters come back
  ASSERT_TRUE(result.ok) << result.error;
  EXPECT_NEAR(result.camera.fx, truth.fx, 0.005 * truth.fx);
  EXPECT_NEAR(result.camera.fy, truth.fy, 0.005 * truth.fy);
  EXPECT_NEAR(result.camera.cx, truth.cx, 2.0);
  EXPECT_NEAR(result.camera.cy, truth.cy, 2.0);
  EXPECT_NEAR(result.camera.distortion[0], truth.distortion[0], 0.02);
  EXPECT_NEAR(result.camera.distortion[1], truth.distortion[1], 0.05);
  EXPECT_DOUBLE_EQ(result.camera.distortion[4], 0.0);  // k3 fixed in trial 2
  EXPECT_LT(result.rms_px, 0.3);
  EXPECT_EQ(result.per_view_rms_px.size(), views.size());
}

TEST(Calibration, TrialOneFitsFocalLengthAndPrincipalPointOnly) {
  vision::CameraIntrinsics truth = reference_like_camera();
  truth.distortion = {0, 0, 0, 0, 0};
  truth.fy = truth.fx;
  const BoardSpec board;
  const auto views = synthetic_views(truth, board, 8);
  const CalibrationResult result = calibrate_camera(views, {640, 480}, board, CalibrationModel::kTrial1);
  ASSERT_TRUE(result.ok) << result.error;
  EXPECT_DOUBLE_EQ(result.camera.fx, result.camera.fy);  // unit aspect ratio
  EXPECT_NEAR(result.camera.fx, truth.fx, 0.005 * truth.fx);
  for (double k : result.camera.distortion)
    EXPECT_EQ(k, 0.0);
}

TEST(Calibration, TooFewBoardsIsAnError) {
  const CalibrationResult result = calibrate_camera({}, {640, 480}, BoardSpec{}, CalibrationModel::kFull);
  EXPECT_FALSE(result.ok);
  EXPECT_NE(result.error.find("at least 3"), std::string::npos);
}

// Three copies of one photograph gave fx 811, fy 769 and "ok" (the true 538): a repeated view is one view.
TEST(Calibration, RepeatedViewsCountOnce) {
  vision::CameraIntrinsics truth = reference_like_camera();
  const BoardSpec board;
  auto views = synthetic_views(truth, board, 2);
  views.push_back(views[0]);
  views.push_back(views[1]);
  CalibrationResult result = calibrate_camera(views, {640, 480}, board, CalibrationModel::kFull);
  EXPECT_FALSE(result.ok);
  EXPECT_NE(result.error.find("at least 3 different views of the board, have 2 (2 repeat"), std::string::npos)
      << result.error;
  views.push_back(synthetic_views(truth, board, 3)[2]);
  result = calibrate_camera(views, {640, 480}, board, CalibrationModel::kTrial1);
  EXPECT_TRUE(result.ok) << result.error;
}

// A hand-held burst: one board pose, moved a few millimetres between shots. The corners differ by pixels,
// so the views are not repeats, but they do not determine the focal length: the photographs' version gave
// fx 613 for 536, "ok", at a better-looking RMS than proper views (integrator tryout).
TEST(Calibration, ABurstOfOneBoardPoseIsRefusedNamingTheSpread) {
  const vision::CameraIntrinsics truth = reference_like_camera();
  const BoardSpec board;
  std::vector<std::vector<cv::Point2f>> views;
  for (int i = 0; i < 5; ++i) {
    sim::CheckerboardView view;
    view.board_to_camera = Eigen::AngleAxisd(0.2, Eigen::Vector3d(1, 0.5, 0).normalized()).toRotationMatrix();
    view.board_origin_in_camera_m = Eigen::Vector3d(-0.1 + 0.004 * i, -0.06 + 0.003 * (i % 2), 0.4);
    const cv::Mat image = sim::render_checkerboard(
        truth, board.inner_corners.width, board.inner_corners.height, board.square_m, view, 0.7, 2.0, i);
    if (auto corners = find_board_corners(image, board)) views.push_back(*corners);
  }
  ASSERT_EQ(views.size(), 5u);
  for (CalibrationModel model :
       {CalibrationModel::kTrial1, CalibrationModel::kTrial2, CalibrationModel::kFull}) {
    const CalibrationResult result = calibrate_camera(views, {640, 480}, board, model);
    EXPECT_FALSE(result.ok) << "fx " << result.camera.fx;
    EXPECT_NE(result.error.find("the views leave the intrinsics "), std::string::npos) << result.error;
    ASSERT_TRUE(result.normal_spread_deg);
    EXPECT_LT(*result.normal_spread_deg, 3.0);
  }
  // Proper views of the same camera pass, and carry their spread: fx's σ is fy's when the ratio is fixed.
  const auto proper = synthetic_views(truth, board, 6);
  const CalibrationResult result = calibrate_camera(proper, {640, 480}, board, CalibrationModel::kTrial1);
  ASSERT_TRUE(result.ok) << result.error;
  ASSERT_GE(result.parameter_sigma.size(), 4u);
  EXPECT_GT(result.parameter_sigma[0], 0.0);
  EXPECT_NEAR(result.parameter_sigma[0], result.parameter_sigma[1], 1e-9 * result.camera.fx);
  EXPECT_LT(result.parameter_sigma[0], 0.02 * result.camera.fx);
}

TEST(Calibration, DistortionMapsVanishAtThePrincipalPointAndGrowOutwards) {
  const vision::CameraIntrinsics camera = reference_like_camera();
  const cv::Mat radial = radial_distortion_map_px(camera);
  EXPECT_LT(radial.at<float>(236, 342), 0.01f);
  EXPECT_GT(radial.at<float>(0, 0), radial.at<float>(120, 170));
  // Hand value at u = cx + 200 px on the principal row: x = 200/536, displacement = x·k1·x²·fx (+ k2 term).
  const double x = 200.0 / 536.0;
  EXPECT_NEAR(radial.at<float>(236, 542), std::abs(x * (-0.27 * x * x + 0.05 * std::pow(x, 4))) * 536.0,
              0.05);
  const cv::Mat tangential = tangential_distortion_map_px(camera);
  EXPECT_NEAR(tangential.at<float>(236, 342), 0.0, 0.01);
}

// The acceptance check of issue 6: OpenCV's left01–left14 against its left_intrinsics.yml.
TEST(Calibration, MatchesOpenCvReferenceOnItsSamplePhotographs) {
  const std::filesystem::path data = "/usr/share/doc/opencv-doc/examples/data";
  if (!std::filesystem::exists(data / "left_intrinsics.yml")) GTEST_SKIP() << "opencv-doc is not installed";
  cv::FileStorage reference((data / "left_intrinsics.yml").string(), cv::FileStorage::READ);
  cv::Mat K;
  reference["camera_matrix"] >> K;
  const BoardSpec board{{9, 6}, 0.025};
  std::vector<std::vector<cv::Point2f>> views;
  for (int i = 1; i <= 14; ++i) {
    char name[32];
    std::snprintf(name, sizeof name, "left%02d.jpg", i);
    const cv::Mat gray = cv::imread((data / name).string(), cv::IMREAD_GRAYSCALE);
    if (gray.empty()) continue;  // left10.jpg is not shipped
    if (auto corners = find_board_corners(gray, board)) views.push_back(*corners);
  }
  ASSERT_GE(views.size(), 12u);
  const CalibrationResult result = calibrate_camera(views, {640, 480}, board, CalibrationModel::kFull);
  ASSERT_TRUE(result.ok) << result.error;
  EXPECT_NEAR(result.camera.fx, K.at<double>(0, 0), 0.01 * K.at<double>(0, 0));
  EXPECT_NEAR(result.camera.fy, K.at<double>(1, 1), 0.01 * K.at<double>(1, 1));
  EXPECT_NEAR(result.camera.cx, K.at<double>(0, 2), 3.0);
  EXPECT_NEAR(result.camera.cy, K.at<double>(1, 2), 3.0);
  EXPECT_LT(result.rms_px, 0.5);
  // Three views are enough when they differ: left01, left02 and left13 (fx 534.5 ± 11.1, σ 2.1 %) were
  // refused at a 2 % limit (review); every 3 of these 13 pass the 5 % one.
  const std::vector<std::vector<cv::Point2f>> three = {views[0], views[1], views[11]};
  const CalibrationResult few = calibrate_camera(three, {640, 480}, board, CalibrationModel::kFull);
  EXPECT_TRUE(few.ok) << few.error;
  ASSERT_TRUE(few.normal_spread_deg);
  EXPECT_GT(*few.normal_spread_deg, 3.0);
}

TEST(Optics, ReproducesTheThesisLensNumbers) {
  // §5.5.1: 4.5 mm, f/2.2, 5.6 µm pixels, 640 × 480 → 53° diagonal, 0.071°; §5.7.2: H = 1.65 m, 805.8 px.
  const OpticsReport r = compute_optics(LensImager{});
  EXPECT_NEAR(r.fov_diagonal_rad * 180 / M_PI, 53.0, 0.1);
  EXPECT_NEAR(r.angular_resolution_rad * 180 / M_PI, 0.071, 0.0005);
  EXPECT_NEAR(r.hyperfocal_m, 1.65, 0.005);
  EXPECT_NEAR(r.depth_of_field_near_m, 0.82, 0.005);  // Fig. 5.7 at the hyperfocal distance
  EXPECT_TRUE(std::isinf(r.depth_of_field_far_m));
  EXPECT_NEAR(r.focal_plane_distance_px, 805.8, 0.1);
  // Closer focus: a finite far limit beyond the subject, a near limit before it.
  LensImager close;
  close.subject_distance_m = 0.55;  // the calibration distance of §5.7.2
  const OpticsReport c = compute_optics(close);
  EXPECT_LT(c.depth_of_field_near_m, 0.55);
  EXPECT_GT(c.depth_of_field_far_m, 0.55);
  EXPECT_GT(c.focal_plane_distance_m, close.focal_length_m);
}

}  // namespace
}  // namespace aumer::calib
