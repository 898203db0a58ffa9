// Ray-cast renderer of the corridor ceiling; see ceiling_renderer.h.
#include "core/sim/ceiling_renderer.h"

#include <algorithm>
#include <cmath>
#include <limits>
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
  // floor by truncation after an offset that keeps any corridor coordinate positive (±10 km)
  const auto ix = static_cast<std::int64_t>(x_m * 100.0 + 1e6) - 1000000;
  const auto iy = static_cast<std::int64_t>(y_m * 100.0 + 1e6) - 1000000;
  std::uint64_t h = static_cast<std::uint64_t>(ix) * 0x9E3779B97F4A7C15ULL ^
                    static_cast<std::uint64_t>(iy) * 0xC2B2AE3D27D4EB4FULL;
  h ^= h >> 29;
  h *= 0xBF58476D1CE4E5B9ULL;
  h ^= h >> 32;
  return static_cast<double>(h & 0xFFFF) * (1.0 / 32767.5) - 1.0;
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

CeilingScene CeilingScene::thesis_lab() {
  CeilingScene scene;
  scene.wall_gray = 200.0;  // door leaves 0.75 × 200 = 150, above the listing's 140
  return scene;
}

std::optional<CameraLook> camera_look(const std::string& name) {
  if (name == "realistic") return CameraLook{CeilingScene::corridor(), SensorEffects::realistic()};
  if (name == "clean") return CameraLook{CeilingScene{}, SensorEffects::clean()};
  if (name == "lab") return CameraLook{CeilingScene::thesis_lab(), SensorEffects::clean()};
  return std::nullopt;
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

  EffectsScratch scratch;
  return apply_sensor_effects(radiance, camera, effects, scratch);
}

cv::Mat apply_sensor_effects(cv::Mat& radiance, const vision::CameraIntrinsics& camera,
                             const SensorEffects& effects, EffectsScratch& scratch) {
  if (effects.bloom_strength > 0) {
    // The glow is smooth (σ = 2 % of the width): blurred at a quarter of the resolution, then enlarged, it
    // costs a sixteenth of a full-size blur and looks the same.
    cv::threshold(radiance, scratch.glow, 250.0, 0.0, cv::THRESH_TOZERO);
    cv::resize(scratch.glow, scratch.small, cv::Size(), 0.25, 0.25, cv::INTER_AREA);
    cv::GaussianBlur(scratch.small, scratch.small, cv::Size(), 0.005 * camera.width);
    cv::resize(scratch.small, scratch.glow, radiance.size(), 0, 0, cv::INTER_LINEAR);
    cv::scaleAdd(scratch.glow, effects.bloom_strength, radiance, radiance);
  }
  const float inverse_half_diagonal_sq =
      4.0f / float(camera.width * camera.width + camera.height * camera.height);
  const float exposure = float(effects.exposure), vignetting = float(effects.vignetting);
  const float gradient = float(effects.gradient_per_width / camera.width),
              offset = float(effects.gain_offset);
  for (int v = 0; v < camera.height; ++v) {
    float* row = radiance.ptr<float>(v);
    const float dv = float(v - camera.cy);
    for (int u = 0; u < camera.width; ++u) {
      const float du = float(u - camera.cx);
      const float r2 = (du * du + dv * dv) * inverse_half_diagonal_sq;
      row[u] = row[u] * exposure * (1.0f - vignetting * r2) * (1.0f + gradient * du) + offset;
    }
  }
  if (effects.blur_sigma_px > 0) {
    cv::GaussianBlur(radiance, scratch.filtered, cv::Size(), effects.blur_sigma_px);
    std::swap(radiance, scratch.filtered);
  }
  if (effects.motion_blur_px >= 1.0) {
    const int length = static_cast<int>(std::lround(effects.motion_blur_px));
    const cv::Mat kernel = cv::Mat::ones(1, length, CV_32F) / static_cast<float>(length);
    cv::filter2D(radiance, scratch.filtered, -1, kernel);
    std::swap(radiance, scratch.filtered);
  }
  if (effects.noise_sigma > 0) {
    scratch.noise.create(radiance.size(), CV_32F);
    cv::RNG rng(effects.seed);
    rng.fill(scratch.noise, cv::RNG::NORMAL, 0.0, effects.noise_sigma);
    cv::add(radiance, scratch.noise, radiance);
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

namespace {

// Fraction of the box [c − h, c + h] inside [lo, hi].
inline float box_overlap(float c, float h, float lo, float hi) {
  const float a = std::max(c - h, lo), b = std::min(c + h, hi);
  return b > a ? (b - a) / (2.0f * h) : 0.0f;
}

// Fraction of the box covered by lines of width w repeating every `period` (centred on multiples).
inline float grid_overlap(float c, float h, float w, float period) {
  const float k = float(int(c / period + 16384.5f) - 16384);  // nearest line (no libm call)
  float sum = box_overlap(c, h, k * period - 0.5f * w, k * period + 0.5f * w);
  if (h > 0.5f * (period - w)) {  // a footprint that reaches the neighbouring lines
    sum += box_overlap(c, h, (k - 1) * period - 0.5f * w, (k - 1) * period + 0.5f * w);
    sum += box_overlap(c, h, (k + 1) * period - 0.5f * w, (k + 1) * period + 0.5f * w);
  }
  return std::min(sum, 1.0f);
}

}  // namespace

CeilingRenderer::CeilingRenderer(const vision::CameraIntrinsics& camera, const CeilingScene& scene)
    : camera_(camera), scene_(scene) {
  const size_t n = size_t(camera.width) * camera.height;
  ray_x_.resize(n);
  ray_y_.resize(n);
  for (int v = 0; v < camera.height; ++v)
    for (int u = 0; u < camera.width; ++u) {
      const Eigen::Vector2d q = camera.pixel_to_normalized({double(u), double(v)});
      ray_x_[size_t(v) * camera.width + u] = float(q.x());
      ray_y_[size_t(v) * camera.width + u] = float(q.y());
    }
  // The panels and vents by stretch of corridor: each cell lists the rectangles within one cell of it, under
  // ones first (the reference's drawing order), so a footprint no larger than a cell finds its candidates in
  // one look-up instead of testing every panel of the corridor.
  for (const CeilingRect& r : scene_.rects) {
    rect_cells_y0_m_ = std::min(rect_cells_y0_m_, r.y_min_m - 2 * kRectCellM);
    rects_y1_m_ = std::max(rects_y1_m_, r.y_max_m + 2 * kRectCellM);
  }
  if (!scene_.rects.empty()) {
    const int cells = int(std::ceil((rects_y1_m_ - rect_cells_y0_m_) / kRectCellM)) + 1;
    rect_cells_.assign(size_t(cells), {});
    for (int pass = 0; pass < 2; ++pass)
      for (size_t k = 0; k < scene_.rects.size(); ++k) {
        const CeilingRect& r = scene_.rects[k];
        if ((r.gray > 255.0) != (pass == 1)) continue;
        const int first = std::max(0, int(std::floor((r.y_min_m - rect_cells_y0_m_) / kRectCellM)) - 1);
        const int last =
            std::min(cells - 1, int(std::floor((r.y_max_m - rect_cells_y0_m_) / kRectCellM)) + 1);
        for (int c = first; c <= last; ++c)
          rect_cells_[size_t(c)].push_back(int(k));
      }
    for (int pass = 0; pass < 2; ++pass)
      for (size_t k = 0; k < scene_.rects.size(); ++k)
        if ((scene_.rects[k].gray > 255.0) == (pass == 1)) rect_order_.push_back(int(k));
  }
}

cv::Mat CeilingRenderer::render(const CameraPoseInWorld& pose, const SensorEffects& effects) {
  const int W = camera_.width, H = camera_.height;
  const Eigen::Matrix3f R = vision::camera_rotation_in_world(pose.yaw_rad, pose.elevation_rad).cast<float>();
  const float h = float(scene_.ceiling_above_camera_m), half_corridor = float(0.5 * scene_.corridor_width_m);
  const float cam_x = float(pose.x_m), cam_y = float(pose.y_m);
  hit_x_.create(H, W, CV_32F);
  hit_y_.create(H, W, CV_32F);
  radiance_.create(H, W, CV_32F);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  // Pass 1: where each pixel's ray meets the ceiling plane (NaN if it looks down or level). The ceiling is a
  // plane, so this is the homography pixel → ceiling, through the ray table (which holds the distortion).
  for (int v = 0; v < H; ++v) {
    float* hx = hit_x_.ptr<float>(v);
    float* hy = hit_y_.ptr<float>(v);
    const float* rx = &ray_x_[size_t(v) * W];
    const float* ry = &ray_y_[size_t(v) * W];
    for (int u = 0; u < W; ++u) {
      const float wx = R(0, 0) * rx[u] + R(0, 1) * ry[u] + R(0, 2);
      const float wy = R(1, 0) * rx[u] + R(1, 1) * ry[u] + R(1, 2);
      const float wz = R(2, 0) * rx[u] + R(2, 1) * ry[u] + R(2, 2);
      const float t = h / wz;
      const bool up = wz > 1e-4f;
      hx[u] = up ? cam_x + t * wx : nan;
      hy[u] = up ? cam_y + t * wy : nan;
    }
  }
  // Pass 2: shade with the pixel's footprint, from the differences to its neighbours. Each feature is tested
  // against the footprint first: most pixels see plain tile and cost the texture and a few comparisons.
  const float half_spacing = float(0.5 * scene_.runner_spacing_m),
              runner_half = float(0.5 * scene_.runner_width_m);
  const float tee_period = float(scene_.cross_tee_spacing_m),
              tee_half = float(0.5 * scene_.cross_tee_width_m);
  const float edge_inner = half_corridor - 0.03f;
  const float floor_gray = float(scene_.floor_gray), wall_gray = float(scene_.wall_gray),
              door_spacing = float(scene_.door_spacing_m), door_width = float(scene_.door_width_m),
              door_frame = float(scene_.door_frame_width_m), door_frame_gray = float(scene_.door_frame_gray);
  const float tile_gray = float(scene_.tile_gray), texture_gray = float(scene_.tile_texture_gray);
  const float runner_gray = float(scene_.runner_gray), tee_gray = float(scene_.cross_tee_gray),
              edge_gray = float(scene_.wall_ceiling_edge_gray);
  for (int v = 0; v < H; ++v) {
    const float* hx = hit_x_.ptr<float>(v);
    const float* hy = hit_y_.ptr<float>(v);
    const float* hx_next = hit_x_.ptr<float>(std::min(v + 1, H - 1));
    const float* hy_next = hit_y_.ptr<float>(std::min(v + 1, H - 1));
    const float* hx_prev = hit_x_.ptr<float>(std::max(v - 1, 0));
    const float* hy_prev = hit_y_.ptr<float>(std::max(v - 1, 0));
    float* out = radiance_.ptr<float>(v);
    std::int64_t last_cell_x = -1, last_cell_y = -1;
    float last_texture = 0.0f;
    for (int u = 0; u < W; ++u) {
      const float X = hx[u], Y = hy[u];
      auto wall_shade = [&]() {
        const size_t i = size_t(v) * W + u;
        const Eigen::Vector3f w = R * Eigen::Vector3f(ray_x_[i], ray_y_[i], 1.0f);
        if (std::abs(w.x()) < 1e-6f) return floor_gray;
        const float t = ((w.x() > 0 ? half_corridor : -half_corridor) - cam_x) / w.x();
        const float z = t * w.z();
        if (t <= 0 || z < -0.6f) return floor_gray;
        // shade_wall in single precision without libm: door frames below the lintel only.
        if (door_spacing <= 0 || z >= 1.5f + door_frame) return wall_gray;
        const float y = cam_y + t * w.y();
        const double cells = double(y) / door_spacing;  // truncated after an offset (±10 km of corridor)
        const float along = float(y - double(std::int64_t(cells + 1e6) - 1000000) * door_spacing);
        if (along >= door_width + door_frame) return wall_gray;
        if (along < door_frame || along > door_width || z > 1.5f) return door_frame_gray;
        return 0.75f * wall_gray;  // the door leaf
      };
      if (!(std::abs(X) < 1e9f)) {
        out[u] = wall_shade();
        continue;
      }
      const int ul = std::max(u - 1, 0), ur = std::min(u + 1, W - 1);
      float dxu = 0.5f * (hx[ur] - hx[ul]), dyu = 0.5f * (hy[ur] - hy[ul]);
      float dxv = 0.5f * (hx_next[u] - hx_prev[u]), dyv = 0.5f * (hy_next[u] - hy_prev[u]);
      if (!(std::abs(dxu) < 1e9f)) dxu = dyu = 0;
      if (!(std::abs(dxv) < 1e9f)) dxv = dyv = 0;
      const float fx = std::max(0.5f * (std::abs(dxu) + std::abs(dxv)), 1e-5f);
      const float fy = std::max(0.5f * (std::abs(dyu) + std::abs(dyv)), 1e-5f);
      const float ax = std::abs(X);
      if (ax - fx >= half_corridor) {  // the footprint lies beyond the wall: the ray meets the wall first
        out[u] = wall_shade();
        continue;
      }
      // The texture is constant over each 10 mm cell: neighbouring pixels near the camera share one.
      const double Xd = X, Yd = Y;
      const auto cell_x = static_cast<std::int64_t>(Xd * 100.0 + 1e6),
                 cell_y = static_cast<std::int64_t>(Yd * 100.0 + 1e6);
      if (cell_x != last_cell_x || cell_y != last_cell_y) {
        last_cell_x = cell_x, last_cell_y = cell_y;
        last_texture = texture_gray * float(tile_texture(Xd, Yd));
      }
      float gray = tile_gray + last_texture;
      auto paint = [&](float coverage, float value) { gray += coverage * (value - gray); };
      // The same order as the reference (shade_ceiling): strip, panels and vents, seams, tees, runners.
      if (ax + fx > edge_inner) paint(1.0f - box_overlap(X, fx, -edge_inner, edge_inner), edge_gray);
      if (!rect_order_.empty()) {
        const float cell = (Y - float(rect_cells_y0_m_)) * (1.0f / float(kRectCellM));
        const std::vector<int>* candidates = &rect_order_;
        if (fy <= float(kRectCellM)) {
          candidates = cell >= 0 && cell < float(rect_cells_.size()) ? &rect_cells_[size_t(cell)] : nullptr;
        }
        if (candidates)
          for (int k : *candidates) {
            const CeilingRect& r = scene_.rects[size_t(k)];
            if (X + fx < r.x_min_m || X - fx > r.x_max_m || Y + fy < r.y_min_m || Y - fy > r.y_max_m)
              continue;
            paint(box_overlap(X, fx, float(r.x_min_m), float(r.x_max_m)) *
                      box_overlap(Y, fy, float(r.y_min_m), float(r.y_max_m)),
                  float(r.gray));
          }
      }
      for (double line_x : scene_.extra_parallel_lines_x_m)
        paint(box_overlap(X, fx, float(line_x - 0.5 * scene_.extra_line_width_m),
                          float(line_x + 0.5 * scene_.extra_line_width_m)),
              float(scene_.extra_line_gray));
      if (tee_period > 0) {
        // Nearest tee by truncation after an offset that keeps Y/period positive (a corridor of ±10 km).
        const float k = float(int(Y / tee_period + 16384.5f) - 16384);
        if (std::abs(Y - k * tee_period) < tee_half + fy)
          paint(grid_overlap(Y, fy, 2.0f * tee_half, tee_period), tee_gray);
        else if (fy > 0.5f * (tee_period - 2.0f * tee_half))
          paint(grid_overlap(Y, fy, 2.0f * tee_half, tee_period), tee_gray);
      }
      if (std::abs(ax - half_spacing) < runner_half + fx || fx > half_spacing - runner_half)
        paint(std::min(1.0f, box_overlap(X, fx, -half_spacing - runner_half, -half_spacing + runner_half) +
                                 box_overlap(X, fx, half_spacing - runner_half, half_spacing + runner_half)),
              runner_gray);
      // The walls themselves where the footprint reaches them.
      if (ax + fx > half_corridor) {
        const float inside = box_overlap(X, fx, -half_corridor, half_corridor);
        gray = inside * gray + (1.0f - inside) * wall_shade();
      }
      out[u] = gray;
    }
  }
  return apply_sensor_effects(radiance_, camera_, effects, scratch_);
}

}  // namespace aumer::sim
