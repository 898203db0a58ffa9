// Manhattan-world vanishing points for any scene (thesis §8.2's "automated strategy for tracking vanishing
// points"): line segments → great circles on the Gaussian sphere → an orthogonal triplet of directions by
// RANSAC over (two lines, one line) samples → least-squares refinement → horizon from the vertical direction.
#pragma once

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "core/vision/camera_model.h"

namespace aumer::vision {

struct LineSegment {
  Eigen::Vector2d a_px, b_px;
};

struct ManhattanFrame {
  bool ok = false;
  std::string error;
  std::vector<Eigen::Vector3d> directions;  // unit, camera frame (x right, y down, z forward), sign free
  std::vector<int> support;                 // inlier segments per direction
  int vertical = -1;                        // index of the direction closest to the image vertical
  Eigen::Vector3d horizon{0, 0, 0};         // a·u + b·v + c = 0 in pixels, a² + b² = 1
};

struct ManhattanSettings {
  double inlier_angle_rad = 0.035;  // segment-to-vanishing-point consistency (≈2°)
  double min_length_px = 0.0;       // 0: 2.5 % of the image diagonal
  int hypotheses = 1500;
  unsigned seed = 12345;
};

// Segments from OpenCV's LSD line segment detector on an 8-bit gray image, collinear fragments of one edge
// merged (merge_collinear_segments), at least min_length_px long.
std::vector<LineSegment> detect_line_segments(const cv::Mat& gray, double min_length_px);

// Fragments of one straight edge joined into one segment: directions within 0.5°, each one's endpoints within
// 2 px of the other's line, overlapping or with a gap under 20 px along it; repeated until none joins.
std::vector<LineSegment> merge_collinear_segments(std::vector<LineSegment> segments);

ManhattanFrame estimate_manhattan_frame(const std::vector<LineSegment>& segments,
                                        const CameraIntrinsics& camera,
                                        const ManhattanSettings& settings = {});

}  // namespace aumer::vision
