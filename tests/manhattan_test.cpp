// Manhattan-world vanishing points: synthetic segments with known directions, and the YUD training split.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <sstream>

#include "app/config/config.h"
#include "core/vision/manhattan.h"

namespace aumer::vision {
namespace {

double angle_deg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::acos(std::min(1.0, std::abs(a.normalized().dot(b.normalized())))) * 180.0 / M_PI;
}

// A 640 × 480 camera like the York Urban Database's.
CameraIntrinsics yud_like_camera() {
  CameraIntrinsics camera;
  camera.width = 640;
  camera.height = 480;
  camera.fx = camera.fy = 675.0;
  camera.cx = 307.5;
  camera.cy = 251.5;
  return camera;
}

TEST(Manhattan, RecoversTheDirectionsOfSyntheticSegments) {
  // GIVEN a 640 × 480 camera rotated by a known amount in a world of axis-aligned 3-D segments
  const CameraIntrinsics camera = yud_like_camera();
  const Eigen::Matrix3d R =
      (Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitY()) * Eigen::AngleAxisd(-0.12, Eigen::Vector3d::UnitX()) *
       Eigen::AngleAxisd(0.04, Eigen::Vector3d::UnitZ()))
          .toRotationMatrix();
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> position(-4, 4), length(0.5, 2.0);
  std::normal_distribution<double> pixel_noise(0.0, 0.3);
  std::vector<LineSegment> segments;
  auto project = [&](const Eigen::Vector3d& p) {
    return Eigen::Vector2d(camera.fx * p.x() / p.z() + camera.cx, camera.fy * p.y() / p.z() + camera.cy);
  };
  while (segments.size() < 300) {
    const int axis = static_cast<int>(segments.size() % 3);
    const Eigen::Vector3d start(position(rng), position(rng), 6.0 + position(rng));
    const Eigen::Vector3d end = start + length(rng) * R.col(axis);
    if (start.z() < 1 || end.z() < 1) continue;
    const Eigen::Vector2d a = project(start), b = project(end);
    if (a.x() < 0 || a.x() > 639 || b.x() < 0 || b.x() > 639 || a.y() < 0 || a.y() > 479 || b.y() < 0 ||
        b.y() > 479)
      continue;
    if ((b - a).norm() < 25) continue;
    segments.push_back({a + Eigen::Vector2d(pixel_noise(rng), pixel_noise(rng)),
                        b + Eigen::Vector2d(pixel_noise(rng), pixel_noise(rng))});
  }
  // and 20 % clutter
  std::uniform_real_distribution<double> u(0, 639), v(0, 479);
  for (int i = 0; i < 60; ++i)
    segments.push_back({{u(rng), v(rng)}, {u(rng), v(rng)}});
  // WHEN the frame is estimated
  const ManhattanFrame frame = estimate_manhattan_frame(segments, camera);
  // THEN each true direction has an estimate within 0.3°, and the vertical is R's y axis
  ASSERT_TRUE(frame.ok) << frame.error;
  ASSERT_EQ(frame.directions.size(), 3u);
  for (int axis = 0; axis < 3; ++axis) {
    double best = 180;
    for (const auto& d : frame.directions)
      best = std::min(best, angle_deg(d, R.col(axis)));
    EXPECT_LT(best, 0.3) << "axis " << axis;
  }
  EXPECT_LT(angle_deg(frame.directions[frame.vertical], R.col(1)), 0.3);
  // The horizon is the image of the plane orthogonal to the vertical: both horizontal VPs lie on it.
  for (int axis : {0, 2}) {
    const Eigen::Vector3d d = R.col(axis);
    const Eigen::Vector3d vp(camera.fx * d.x() + camera.cx * d.z(), camera.fy * d.y() + camera.cy * d.z(),
                             d.z());
    const double distance_px = std::abs(frame.horizon.dot(vp)) / std::abs(vp.z());
    EXPECT_LT(distance_px / std::max(1.0, (vp.head<2>() / vp.z()).norm() / 1000.0), 3.0);
  }
  EXPECT_NEAR(frame.horizon.head<2>().norm(), 1.0, 1e-12);
}

TEST(Manhattan, TooFewSegmentsIsAnError) {
  const ManhattanFrame frame = estimate_manhattan_frame({{{0, 0}, {100, 100}}}, CameraIntrinsics{});
  EXPECT_FALSE(frame.ok);
  EXPECT_FALSE(frame.error.empty());
}

// RANSAC always has a best frame: one circle's LSD pieces gave three "directions" and a horizon 20° off
// level, ok (researcher tryout). Curves are no Manhattan scene.
TEST(Manhattan, CurvesAreNoManhattanScene) {
  const CameraIntrinsics camera = yud_like_camera();
  cv::Mat one(480, 640, CV_8U, cv::Scalar(255)), three = one.clone();
  cv::circle(one, {320, 240}, 200, cv::Scalar(0), 3, cv::LINE_AA);
  for (int radius : {200, 140, 80})
    cv::circle(three, {320, 240}, radius, cv::Scalar(0), 3, cv::LINE_AA);
  cv::ellipse(three, {200, 200}, {150, 80}, 0, 0, 360, cv::Scalar(0), 3, cv::LINE_AA);
  for (const cv::Mat& gray : {one, three}) {
    const auto segments = detect_line_segments(gray, 0.025 * std::hypot(gray.cols, gray.rows));
    ASSERT_GE(segments.size(), 6u) << "enough pieces for RANSAC to try";
    const ManhattanFrame frame = estimate_manhattan_frame(segments, camera);
    EXPECT_FALSE(frame.ok);
    EXPECT_EQ(frame.error.rfind("no Manhattan structure: ", 0), 0u) << frame.error;
  }
}

// One direction only (parallel stripes and two cross lines): every segment is explained, and what fails is
// the second direction's support, which the error says (a CLI audit: "explain 6 of 6 segments" read as a
// pass).
TEST(Manhattan, OneDirectionAloneIsNamedByTheWeakSecond) {
  const CameraIntrinsics camera = yud_like_camera();
  cv::Mat gray(480, 640, CV_8U, cv::Scalar(255));
  for (int x = 40; x < 620; x += 40)
    cv::line(gray, {x, 40}, {x, 440}, cv::Scalar(0), 3, cv::LINE_AA);
  cv::line(gray, {20, 200}, {620, 200}, cv::Scalar(0), 3, cv::LINE_AA);
  const auto segments = detect_line_segments(gray, 0.025 * std::hypot(gray.cols, gray.rows));
  const ManhattanFrame frame = estimate_manhattan_frame(segments, camera);
  EXPECT_FALSE(frame.ok);
  EXPECT_EQ(frame.error.rfind("no Manhattan structure: the second best supported direction has ", 0), 0u)
      << frame.error;
  EXPECT_NE(frame.error.find(", under 10 "), std::string::npos) << frame.error;
}

// Cases checked by hand: fragments of one edge become one segment spanning them; a parallel edge 5 px away,
// a piece 1° off, and one beyond a 30 px gap stay apart; the order of the endpoints does not matter.
TEST(Manhattan, CollinearFragmentsOfOneEdgeAreJoinedAndOthersKept) {
  using S = LineSegment;
  // GIVEN an edge y = 100 from x = 0 to 300 broken into three pieces (a 10 px gap, an overlap, one reversed),
  // with 0.3 px of jitter across it (each piece within 0.2° of level)
  std::vector<S> pieces{
      {{0, 100.0}, {90, 100.3}}, {{100, 100.2}, {200, 100.0}}, {{300, 100.0}, {190, 100.3}}};
  // AND a parallel edge 5 px below, a piece tilted 1°, and a piece beyond a 30 px gap on the first line
  pieces.push_back({{0, 105}, {100, 105}});
  const double tilt = 1.0 * M_PI / 180.0;
  pieces.push_back({{0, 200}, {100 * std::cos(tilt), 200 + 100 * std::sin(tilt)}});
  pieces.push_back(
      {{100, 200 + 100 * std::sin(tilt)}, {200, 200 + 100 * std::sin(tilt)}});  // level, at its end
  pieces.push_back({{330, 100}, {400, 100}});
  // WHEN they are merged
  std::vector<S> merged = merge_collinear_segments(pieces);
  // THEN the three pieces are one segment from x ≈ 0 to 300 on y ≈ 100; the other four are as they were
  ASSERT_EQ(merged.size(), 5u);
  std::sort(merged.begin(), merged.end(),
            [](const S& a, const S& b) { return (a.b_px - a.a_px).norm() > (b.b_px - b.a_px).norm(); });
  const S& edge = merged[0];
  EXPECT_NEAR(std::min(edge.a_px.x(), edge.b_px.x()), 0.0, 0.1);
  EXPECT_NEAR(std::max(edge.a_px.x(), edge.b_px.x()), 300.0, 0.1);
  EXPECT_NEAR(edge.a_px.y(), 100.1, 0.3);
  EXPECT_NEAR(edge.b_px.y(), 100.1, 0.3);
  for (std::size_t k = 1; k < merged.size(); ++k)
    EXPECT_LT((merged[k].b_px - merged[k].a_px).norm(), 101.0) << k;
  // AND nothing changes a set where no two pieces belong together
  const std::vector<S> apart{{{0, 0}, {50, 0}}, {{0, 10}, {50, 10}}};
  EXPECT_EQ(merge_collinear_segments(apart).size(), 2u);
  EXPECT_TRUE(merge_collinear_segments({}).empty());
}

// The York Urban training split, scored as CONVENTIONS.md describes; skipped where ../shared is absent.
TEST(Manhattan, YorkUrbanTrainingHorizonAucAbove90Percent) {
  const std::filesystem::path data = AUMER_SOURCE_DIR "/../shared/data/yud-train";
  if (!std::filesystem::exists(data / "horizon.csv")) GTEST_SKIP() << "no " << data;
  const auto config = app::load_config((data / "camera.yaml").string());
  ASSERT_TRUE(config.config) << config.error;
  const CameraIntrinsics camera = config.config->camera;
  std::ifstream csv(data / "horizon.csv");
  std::string line;
  std::getline(csv, line);
  std::vector<double> errors;
  while (std::getline(csv, line)) {
    std::stringstream row(line);
    std::string name, a, b, c;
    std::getline(row, name, ',');
    std::getline(row, a, ',');
    std::getline(row, b, ',');
    std::getline(row, c, ',');
    const Eigen::Vector3d truth(std::stod(a), std::stod(b), std::stod(c));
    const cv::Mat gray = cv::imread((data / "images" / (name + ".jpg")).string(), cv::IMREAD_GRAYSCALE);
    ASSERT_FALSE(gray.empty()) << name;
    const ManhattanFrame frame = estimate_manhattan_frame(
        detect_line_segments(gray, 0.025 * std::hypot(gray.cols, gray.rows)), camera);
    if (!frame.ok) {
      errors.push_back(1e9);
      continue;
    }
    auto v_at = [](const Eigen::Vector3d& l, double u) { return -(l.x() * u + l.z()) / l.y(); };
    errors.push_back(std::max(std::abs(v_at(frame.horizon, 0) - v_at(truth, 0)),
                              std::abs(v_at(frame.horizon, 639) - v_at(truth, 639))) /
                     480.0);
  }
  ASSERT_EQ(errors.size(), 51u);
  double auc = 0;
  const int steps = 1000;
  for (int k = 0; k < steps; ++k) {
    const double threshold = 0.25 * (k + 0.5) / steps;
    auc += std::count_if(errors.begin(), errors.end(), [&](double e) { return e <= threshold; }) /
           double(errors.size());
  }
  auc /= steps;
  RecordProperty("horizon_auc_percent", std::to_string(100 * auc));
  EXPECT_GE(auc, 0.90);
}

}  // namespace
}  // namespace aumer::vision
