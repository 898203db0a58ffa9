// Ray-cast renderer of the corridor ceiling; see ceiling_renderer.h.
#include "core/sim/ceiling_renderer.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace aumer::sim {
namespace {

// Distance of `value` to the nearest multiple of `period`.
double distance_to_grid(double value, double period) {
  const double k = std::round(value / period);
  return std::abs(value - k * period);
}

// Deterministic value noise in [−1, 1] on a 10 mm lattice: the fissures of mineral-fibre tiles.
double tile_texture(double x_m, double y_m) {
  const auto ix = static_cast<std::int64_t>(std::floor(x_m * 100.0));
  const auto iy = static_cast<std::int64_t>(std::floor(y_m * 100.0));
  std::uint64_t h = static_cast<std::uint64_t>(ix) * 0x9E3779B97F4A7C15ULL ^
                    static_cast<std::uint64_t>(iy) * 0xC2B2AE3D27D4EB4FULL;
  h ^= h >> 29;
  h *= 0xBF58476D1CE4E5B9ULL;
  h ^= h >> 32;
  return static_cast<double>(h & 0xFFFF) / 32767.5 - 1.0;
}

double shade_ceiling(const CeilingScene& scene, double x_m, double y_m) {
  double gray = scene.tile_gray + scene.tile_texture_gray * tile_texture(x_m, y_m);
  const double half_corridor = 0.5 * scene.corridor_width_m;
  if (half_corridor - std::abs(x_m) < 0.03) gray = scene.wall_ceiling_edge_gray;
  for (const CeilingRect& r : scene.rects)
    if (r.gray <= 255.0 && x_m >= r.x_min_m && x_m <= r.x_max_m && y_m >= r.y_min_m && y_m <= r.y_max_m)
      gray = r.gray;  // vents and trays: drawn under the grid
  for (const CeilingRect& r : scene.rects)
    if (r.gray > 255.0 && x_m >= r.x_min_m && x_m <= r.x_max_m && y_m >= r.y_min_m && y_m <= r.y_max_m)
      gray = r.gray;  // light panels: flush with the tiles
  for (double line_x : scene.extra_parallel_lines_x_m)
    if (std::abs(x_m - line_x) < 0.5 * scene.extra_line_width_m) gray = scene.extra_line_gray;
  if (scene.cross_tee_spacing_m > 0 &&
      distance_to_grid(y_m, scene.cross_tee_spacing_m) < 0.5 * scene.cross_tee_width_m)
    gray = scene.cross_tee_gray;
  const double half_spacing = 0.5 * scene.runner_spacing_m;
  if (std::abs(std::abs(x_m) - half_spacing) < 0.5 * scene.runner_width_m) gray = scene.runner_gray;
  return gray;
}

double shade_wall(const CeilingScene& scene, double y_m, double z_m) {
  // Door frames: two posts and a lintel 1.5 m above the camera (doors 2.1 m high, camera ~0.6 m up).
  if (scene.door_spacing_m > 0 && z_m < 1.5 + scene.door_frame_width_m) {
    const double along = y_m - std::floor(y_m / scene.door_spacing_m) * scene.door_spacing_m;
    const double fw = scene.door_frame_width_m;
    if (along < scene.door_width_m + fw) {
      const bool post = along < fw || along > scene.door_width_m;
      const bool lintel = z_m > 1.5;
      if (post || lintel) return scene.door_frame_gray;
      return scene.wall_gray * 0.75;  // the door leaf
    }
  }
  return scene.wall_gray;
}

// Radiance along one ray from the camera at (cx, cy, 0) in world direction w.
double shade_ray(const CeilingScene& scene, double cam_x, double cam_y, const Eigen::Vector3d& w) {
  const double h = scene.ceiling_above_camera_m;
  const double half_corridor = 0.5 * scene.corridor_width_m;
  const double t_ceiling = w.z() > 1e-12 ? h / w.z() : INFINITY;
  double t_wall = INFINITY;
  if (std::abs(w.x()) > 1e-12) t_wall = ((w.x() > 0 ? half_corridor : -half_corridor) - cam_x) / w.x();
  if (t_ceiling <= t_wall) return shade_ceiling(scene, cam_x + t_ceiling * w.x(), cam_y + t_ceiling * w.y());
  if (std::isfinite(t_wall)) {
    const double z = t_wall * w.z();
    if (z > -0.6) return shade_wall(scene, cam_y + t_wall * w.y(), z);
  }
  return scene.floor_gray;
}

}  // namespace

CeilingScene CeilingScene::corridor() {
  CeilingScene scene;
  for (int k = -4; k < 12; ++k) {
    const double y0 = 0.6 + 2.44 * k;
    scene.rects.push_back({-0.30, 0.30, y0, y0 + 1.22, 330.0});
  }
  return scene;
}

SensorEffects SensorEffects::clean() {
  return SensorEffects{};
}

SensorEffects SensorEffects::realistic() {
  SensorEffects e;
  e.noise_sigma = 3.0;
  e.blur_sigma_px = 0.6;
  e.vignetting = 0.15;
  e.bloom_strength = 0.6;
  return e;
}

cv::Mat render_ceiling(const vision::CameraIntrinsics& camera, const CameraPoseInWorld& pose,
                       const CeilingScene& scene, const SensorEffects& effects) {
  const int n = std::max(1, effects.supersampling);
  const Eigen::Matrix3d rotation = vision::camera_rotation_in_world(pose.yaw_rad, pose.elevation_rad);
  cv::Mat radiance(camera.height, camera.width, CV_32F);
  const bool distorted = camera.has_distortion();
  for (int v = 0; v < camera.height; ++v) {
    float* row = radiance.ptr<float>(v);
    for (int u = 0; u < camera.width; ++u) {
      double sum = 0.0;
      for (int j = 0; j < n; ++j) {
        for (int i = 0; i < n; ++i) {
          const Eigen::Vector2d pixel(u - 0.5 + (i + 0.5) / n, v - 0.5 + (j + 0.5) / n);
          const Eigen::Vector2d q = distorted ? camera.pixel_to_normalized(pixel)
                                              : Eigen::Vector2d((pixel.x() - camera.cx) / camera.fx,
                                                                (pixel.y() - camera.cy) / camera.fy);
          sum += shade_ray(scene, pose.x_m, pose.y_m, rotation * Eigen::Vector3d(q.x(), q.y(), 1.0));
        }
      }
      row[u] = static_cast<float>(sum / (n * n));
    }
  }

  if (effects.bloom_strength > 0) {
    cv::Mat glow;
    cv::threshold(radiance, glow, 250.0, 0.0, cv::THRESH_TOZERO);
    cv::GaussianBlur(glow, glow, cv::Size(), 0.02 * camera.width);
    radiance += effects.bloom_strength * glow;
  }
  const double half_diagonal = 0.5 * std::hypot(camera.width, camera.height);
  for (int v = 0; v < camera.height; ++v) {
    float* row = radiance.ptr<float>(v);
    for (int u = 0; u < camera.width; ++u) {
      const double r = std::hypot(u - camera.cx, v - camera.cy) / half_diagonal;
      const double factor = effects.exposure * (1.0 - effects.vignetting * r * r) *
                            (1.0 + effects.gradient_per_width * (u - camera.cx) / camera.width);
      row[u] = static_cast<float>(row[u] * factor + effects.gain_offset);
    }
  }
  if (effects.blur_sigma_px > 0) cv::GaussianBlur(radiance, radiance, cv::Size(), effects.blur_sigma_px);
  if (effects.motion_blur_px >= 1.0) {
    const int length = static_cast<int>(std::lround(effects.motion_blur_px));
    const cv::Mat kernel = cv::Mat::ones(1, length, CV_32F) / static_cast<float>(length);
    cv::filter2D(radiance, radiance, -1, kernel);
  }
  if (effects.noise_sigma > 0) {
    cv::Mat noise(radiance.size(), CV_32F);
    cv::RNG rng(effects.seed);
    rng.fill(noise, cv::RNG::NORMAL, 0.0, effects.noise_sigma);
    radiance += noise;
  }
  cv::Mat image;
  radiance.convertTo(image, CV_8U);  // rounds and saturates to 0–255
  if (effects.jpeg_quality > 0) {
    std::vector<uchar> bytes;
    cv::imencode(".jpg", image, bytes, {cv::IMWRITE_JPEG_QUALITY, effects.jpeg_quality});
    image = cv::imdecode(bytes, cv::IMREAD_GRAYSCALE);
  }
  return image;
}

}  // namespace aumer::sim
