// Ray-cast renderer of the corridor ceiling; see ceiling_renderer.h.
#include "core/sim/ceiling_renderer.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <limits>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace aumer::sim {
namespace {

// The row stages are also compiled for AVX2 (8 floats a step instead of SSE2's 4) and picked at load time for
// the machine's processor. AVX2 without FMA: the same IEEE operations, so the same image on any x86-64. Not
// under the sanitizers, whose runtimes and load-time resolvers do not mix.
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && !defined(__SANITIZE_ADDRESS__) && \
    !defined(__SANITIZE_THREAD__)
#define AUMER_ROW_STAGE __attribute__((target_clones("avx2", "default")))
#else
#define AUMER_ROW_STAGE
#endif

// One row of the simulated camera's gain, r · (e · (1 − k·r²) · (1 + g·du)) + offset, with the columns' du
// and 1 + g·du computed once a frame, du and dv as floats of u − cx and v − cy: the same float operations,
// and so the same values, as computing each pixel's gain whole.
AUMER_ROW_STAGE void gain_row(int W, float dv_sq, const float* __restrict du, const float* __restrict slope,
                              float exposure, float vignetting, float inverse_half_diagonal_sq, float offset,
                              float* __restrict row) {
  for (int u = 0; u < W; ++u) {
    const float r2 = (du[u] * du[u] + dv_sq) * inverse_half_diagonal_sq;
    row[u] = row[u] * (exposure * (1.0f - vignetting * r2) * slope[u]) + offset;
  }
}

// Distance of `value` to the nearest multiple of `period`.
double distance_to_grid(double value, double period) {
  const double k = std::round(value / period);
  return std::abs(value - k * period);
}

// Deterministic value noise in [−1, 1] on a 10 mm lattice (cell indices): the fissures of mineral-fibre
// tiles.
inline double cell_texture(std::int64_t ix, std::int64_t iy) {
  std::uint64_t h = static_cast<std::uint64_t>(ix) * 0x9E3779B97F4A7C15ULL ^
                    static_cast<std::uint64_t>(iy) * 0xC2B2AE3D27D4EB4FULL;
  h ^= h >> 29;
  h *= 0xBF58476D1CE4E5B9ULL;
  h ^= h >> 32;
  return static_cast<double>(int(h & 0xFFFF)) * (1.0 / 32767.5) - 1.0;  // via int: it vectorises
}

double tile_texture(double x_m, double y_m) {
  // floor by truncation after an offset that keeps any corridor coordinate positive (±10 km)
  return cell_texture(static_cast<std::int64_t>(x_m * 100.0 + 1e6) - 1000000,
                      static_cast<std::int64_t>(y_m * 100.0 + 1e6) - 1000000);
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
  const Eigen::Matrix3d rotation =
      vision::camera_rotation_in_world(pose.yaw_rad, pose.elevation_rad, pose.roll_rad);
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
  const bool unit_gain = exposure == 1.0f && vignetting == 0.0f && gradient == 0.0f && offset == 0.0f;
  if (scratch.simulated_camera) {
    // The gain computed whole and then applied, r · (e · a · b), row by row (gain_row vectorises); none at
    // all when it is 1 (the clean looks).
    if (!unit_gain) {
      scratch.column_du.resize(size_t(camera.width));
      scratch.column_slope.resize(size_t(camera.width));
      for (int u = 0; u < camera.width; ++u) {
        scratch.column_du[size_t(u)] = float(u - camera.cx);
        scratch.column_slope[size_t(u)] = 1.0f + gradient * scratch.column_du[size_t(u)];
      }
      for (int v = 0; v < camera.height; ++v) {
        const float dv = float(v - camera.cy);
        gain_row(camera.width, dv * dv, scratch.column_du.data(), scratch.column_slope.data(), exposure,
                 vignetting, inverse_half_diagonal_sq, offset, radiance.ptr<float>(v));
      }
    }
  } else {
    for (int v = 0; v < camera.height; ++v) {
      float* row = radiance.ptr<float>(v);
      const float dv = float(v - camera.cy);
      for (int u = 0; u < camera.width; ++u) {
        const float du = float(u - camera.cx);
        const float r2 = (du * du + dv * dv) * inverse_half_diagonal_sq;
        row[u] = row[u] * exposure * (1.0f - vignetting * r2) * (1.0f + gradient * du) + offset;
      }
    }
  }
  if (effects.blur_sigma_px > 0) {
    // The simulated camera's kernel stops at ±2.5 σ (the reference's default, for floats, at ±4 σ: weights
    // below 10⁻⁵ at σ = 0.6).
    const int half = scratch.simulated_camera ? std::max(1, int(std::ceil(2.5 * effects.blur_sigma_px))) : 0;
    cv::GaussianBlur(radiance, scratch.filtered, cv::Size(2 * half + 1, 2 * half + 1) * int(half > 0),
                     effects.blur_sigma_px);
    std::swap(radiance, scratch.filtered);
  }
  if (effects.motion_blur_px >= 1.0) {
    const int length = static_cast<int>(std::lround(effects.motion_blur_px));
    const cv::Mat kernel = cv::Mat::ones(1, length, CV_32F) / static_cast<float>(length);
    cv::filter2D(radiance, scratch.filtered, -1, kernel);
    std::swap(radiance, scratch.filtered);
  }
  if (effects.noise_sigma > 0 && scratch.simulated_camera) {
    // A window of the bank at an offset drawn from the frame's seed: 321 × 241 windows, each Gaussian and
    // white (and reproducible by seed), for the price of an addition instead of 76 800 draws (0.23 ms a
    // frame).
    if (scratch.noise_bank.rows != 2 * radiance.rows || scratch.noise_bank.cols != 2 * radiance.cols) {
      scratch.noise_bank.create(2 * radiance.rows, 2 * radiance.cols, CV_32F);
      cv::RNG bank_rng(0x5EEDBA4Bu);
      bank_rng.fill(scratch.noise_bank, cv::RNG::NORMAL, 0.0, 1.0);
    }
    cv::RNG rng(effects.seed);
    const int dx = rng.uniform(0, radiance.cols + 1), dy = rng.uniform(0, radiance.rows + 1);
    cv::scaleAdd(scratch.noise_bank(cv::Rect(dx, dy, radiance.cols, radiance.rows)), effects.noise_sigma,
                 radiance, radiance);
  } else if (effects.noise_sigma > 0) {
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

// c ? a : b with both computed, as bit operations: a ternary whose arm reads memory is a branch to GCC 12's
// vectoriser (a load it cannot prove safe to perform unconditionally), this is a select.
inline float pick(bool c, float a, float b) {
  std::uint32_t bits_a, bits_b;
  std::memcpy(&bits_a, &a, sizeof a);
  std::memcpy(&bits_b, &b, sizeof b);
  const std::uint32_t mask = 0u - std::uint32_t(c);
  const std::uint32_t bits = (bits_a & mask) | (bits_b & ~mask);
  float out;
  std::memcpy(&out, &bits, sizeof out);
  return out;
}

// Fraction of the box [c − h, c + h] inside [lo, hi].
inline float box_overlap(float c, float h, float lo, float hi) {
  const float a = std::max(c - h, lo), b = std::min(c + h, hi);
  return std::max(b - a, 0.0f) / (2.0f * h);  // no branch: the renderer's loops vectorise
}

// Fraction of the box covered by lines of width w repeating every `period` (centred on multiples).
inline float grid_overlap(float c, float h, float w, float period) {
  const float k = float(int(c / period + 16384.5f) - 16384);  // nearest line (no libm call)
  const float nearest = box_overlap(c, h, k * period - 0.5f * w, k * period + 0.5f * w);
  // A footprint that reaches the neighbouring lines adds them (summed in this order, without a branch).
  const float with_previous =
      nearest + box_overlap(c, h, (k - 1) * period - 0.5f * w, (k - 1) * period + 0.5f * w);
  const float with_both =
      with_previous + box_overlap(c, h, (k + 1) * period - 0.5f * w, (k + 1) * period + 0.5f * w);
  return std::min(h > 0.5f * (period - w) ? with_both : nearest, 1.0f);
}

// The stages of CeilingRenderer::draw's pass 2, each over one row's plain arrays. Each feature is painted
// in the reference's order (strip, panels and vents, seams, tees, runners; see shade_ceiling) with a coverage
// that is exactly zero where the feature does not reach the footprint, so a stage leaves the gray bit for bit
// as it was where it does not apply, and the image equals that of the per-pixel shader with a branch per
// feature these replaced. They are functions of their own, with restrict pointers, because GCC 12 vectorises
// them so and not inside the row loop.
struct Row {
  float *x, *y, *fx, *fy, *gray, *wall;  // hit point (0 off the ceiling), footprint half-sizes, ceiling, wall
  int *cell_x, *cell_y;                  // texture cell
};
struct RowScene {
  float half_spacing, runner_half, runner_gray, tee_period, tee_half, tee_gray, tile_gray, texture_gray,
      half_corridor, edge_inner, edge_gray;
};
struct RowWalls {
  Eigen::Matrix3f rotation;
  float cam_x, cam_y, half_corridor, floor_gray, wall_gray, door_spacing, door_width, door_frame,
      door_frame_gray;
  double per_door_spacing;  // 1 / door_spacing
};

inline bool on_ceiling(float hit_x, float fx, float half_corridor) {
  return (std::abs(hit_x) < 1e9f) & (std::abs(hit_x) - fx < half_corridor);
}
// The pixel shows the wall: its ray meets it (or the floor) first, or its footprint reaches it.
inline bool needs_wall(float hit_x, float fx, float half_corridor) {
  return !(std::abs(hit_x) < 1e9f) | (std::abs(hit_x) + fx > half_corridor);
}

struct RowSpans {
  int ceiling_lo, ceiling_hi;  // the first and one past the last pixel on the ceiling
  int inner_lo, inner_hi;      // the same for pixels whose footprint does not reach the walls
};
// By index reductions, which vectorise where the scans from either end would not.
AUMER_ROW_STAGE RowSpans row_spans(int W, const float* __restrict hx, const float* __restrict FX,
                                   float half_corridor) {
  int ceiling_lo = W, ceiling_hi = 0, inner_lo = W, inner_hi = 0;
#pragma omp simd reduction(min : ceiling_lo, inner_lo) reduction(max : ceiling_hi, inner_hi)
  for (int u = 0; u < W; ++u) {
    const bool ceiling = on_ceiling(hx[u], FX[u], half_corridor),
               inner = !needs_wall(hx[u], FX[u], half_corridor);
    ceiling_lo = std::min(ceiling_lo, ceiling ? u : W);
    ceiling_hi = std::max(ceiling_hi, ceiling ? u + 1 : 0);
    inner_lo = std::min(inner_lo, inner ? u : W);
    inner_hi = std::max(inner_hi, inner ? u + 1 : 0);
  }
  if (ceiling_lo >= ceiling_hi) ceiling_lo = ceiling_hi = 0;
  if (inner_lo >= inner_hi) inner_lo = inner_hi = ceiling_lo;
  return {ceiling_lo, ceiling_hi, inner_lo, inner_hi};
}

AUMER_ROW_STAGE bool any_needs_wall(int lo, int hi, const float* __restrict hx, const float* __restrict FX,
                                    float half_corridor) {
  int count = 0;
#pragma omp simd reduction(+ : count)
  for (int u = lo; u < hi; ++u)
    count += needs_wall(hx[u], FX[u], half_corridor) ? 1 : 0;
  return count > 0;
}

// The extent of a row's footprints: min of X − FX, max of X + FX, and the same in Y, and the largest FY.
struct FootprintBounds {
  float x0, x1, y0, y1, fy_max;
};
AUMER_ROW_STAGE FootprintBounds footprint_bounds(int lo, int hi, const float* __restrict X,
                                                 const float* __restrict Y, const float* __restrict FX,
                                                 const float* __restrict FY) {
  float x0 = INFINITY, x1 = -INFINITY, y0 = INFINITY, y1 = -INFINITY, fy_max = -INFINITY;
  // OpenMP's simd reduction (-fopenmp-simd, no runtime): GCC vectorises float min/max reductions only so or
  // under -ffinite-math-only; the values here are finite.
#pragma omp simd reduction(min : x0, y0) reduction(max : x1, y1, fy_max)
  for (int u = lo; u < hi; ++u) {  // written out as selects: std::min's form does not vectorise
    const float left = X[u] - FX[u], right = X[u] + FX[u], bottom = Y[u] - FY[u], top = Y[u] + FY[u];
    x0 = left < x0 ? left : x0;
    x1 = right > x1 ? right : x1;
    y0 = bottom < y0 ? bottom : y0;
    y1 = top > y1 ? top : y1;
    fy_max = FY[u] > fy_max ? FY[u] : fy_max;
  }
  return {x0, x1, y0, y1, fy_max};
}

// The footprint from the differences to the neighbours (the hit rows' padding repeats the border pixels, so
// the border's differences are one-sided); pixels off the ceiling get (0, 0) so that the stages compute on
// finite numbers (their results there are replaced by the walls').
AUMER_ROW_STAGE void footprints(int W, const float* hx, const float* hy, const float* hx_prev,
                                const float* hx_next, const float* hy_prev, const float* hy_next,
                                float* __restrict X, float* __restrict Y, float* __restrict FX,
                                float* __restrict FY) {
  for (int u = 0; u < W; ++u) {
    float dxu = 0.5f * (hx[u + 1] - hx[u - 1]), dyu = 0.5f * (hy[u + 1] - hy[u - 1]);
    float dxv = 0.5f * (hx_next[u] - hx_prev[u]), dyv = 0.5f * (hy_next[u] - hy_prev[u]);
    const bool along_u = std::abs(dxu) < 1e9f, along_v = std::abs(dxv) < 1e9f;
    dxu = pick(along_u, dxu, 0.0f);
    dyu = pick(along_u, dyu, 0.0f);
    dxv = pick(along_v, dxv, 0.0f);
    dyv = pick(along_v, dyv, 0.0f);
    FX[u] = std::max(0.5f * (std::abs(dxu) + std::abs(dxv)), 1e-5f);
    FY[u] = std::max(0.5f * (std::abs(dyu) + std::abs(dyv)), 1e-5f);
    const bool on_plane = std::abs(hx[u]) < 1e9f;
    X[u] = pick(on_plane, hx[u], 0.0f);
    Y[u] = pick(on_plane, hy[u], 0.0f);
  }
}

// Pass 1's row: where each pixel's ray (the ray table's rx, ry) meets the ceiling plane h above the camera,
// NaN where it looks down or level.
AUMER_ROW_STAGE void ceiling_hits(int W, const float* __restrict rx, const float* __restrict ry,
                                  const Eigen::Matrix3f& R, float h, float cam_x, float cam_y,
                                  float* __restrict hx, float* __restrict hy) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (int u = 0; u < W; ++u) {
    const float wx = R(0, 0) * rx[u] + R(0, 1) * ry[u] + R(0, 2);
    const float wy = R(1, 0) * rx[u] + R(1, 1) * ry[u] + R(1, 2);
    const float wz = R(2, 0) * rx[u] + R(2, 1) * ry[u] + R(2, 2);
    const float t = h / wz;
    const bool up = wz > 1e-4f;
    hx[u] = pick(up, cam_x + t * wx, nan);
    hy[u] = pick(up, cam_y + t * wy, nan);
  }
}

// The 10 mm texture cell of each pixel, as tile_texture computes it (truncation after an offset of 10 km;
// clamped to ±1000 km, far beyond any corridor, so that the int holds it).
AUMER_ROW_STAGE void texture_cells(int lo, int hi, const float* __restrict X, const float* __restrict Y,
                                   int* __restrict CX, int* __restrict CY) {
  for (int u = lo; u < hi; ++u) {
    CX[u] = int(double(std::clamp(X[u], -1e6f, 1e6f)) * 100.0 + 1e6) - 1000000;
    CY[u] = int(double(std::clamp(Y[u], -1e6f, 1e6f)) * 100.0 + 1e6) - 1000000;
  }
}

// The tile and its texture (cell_texture inlines here, and GCC emulates its 64-bit products with AVX2's).
AUMER_ROW_STAGE void tile(int lo, int hi, const int* __restrict CX, const int* __restrict CY,
                          const RowScene& s, float* __restrict G) {
  const float tile_gray = s.tile_gray, texture_gray = s.texture_gray;
  for (int u = lo; u < hi; ++u)
    G[u] = tile_gray + texture_gray * float(cell_texture(CX[u], CY[u]));
}

// The shaded strip where the wall meets the ceiling.
AUMER_ROW_STAGE void strip(int lo, int hi, const float* __restrict X, const float* __restrict FX,
                           const RowScene& s, float* __restrict G) {
  for (int u = lo; u < hi; ++u) {
    const bool reaches = std::abs(X[u]) + FX[u] > s.edge_inner;
    const float coverage = pick(reaches, 1.0f - box_overlap(X[u], FX[u], -s.edge_inner, s.edge_inner), 0.0f);
    G[u] += coverage * (s.edge_gray - G[u]);
  }
}

// The float thresholds equal to comparing a float with a double: f < d ⇔ f < float_at_or_above(d), and
// f > d ⇔ f > float_at_or_below(d) (no float lies strictly between the two neighbours of d).
float float_at_or_above(double d) {
  const float f = float(d);
  return double(f) < d ? std::nextafter(f, INFINITY) : f;
}
float float_at_or_below(double d) {
  const float f = float(d);
  return double(f) > d ? std::nextafter(f, -INFINITY) : f;
}

AUMER_ROW_STAGE void rectangle(int lo, int hi, const float* __restrict X, const float* __restrict Y,
                               const float* __restrict FX, const float* __restrict FY, const CeilingRect& r,
                               float* __restrict G) {
  const float x0 = float(r.x_min_m), x1 = float(r.x_max_m), y0 = float(r.y_min_m), y1 = float(r.y_max_m),
              gray = float(r.gray);
  // The reference's test of the footprint against the rectangle (in double), in float.
  const float left = float_at_or_above(r.x_min_m), right = float_at_or_below(r.x_max_m),
              bottom = float_at_or_above(r.y_min_m), top = float_at_or_below(r.y_max_m);
  for (int u = lo; u < hi; ++u) {
    const bool outside =
        (X[u] + FX[u] < left) | (X[u] - FX[u] > right) | (Y[u] + FY[u] < bottom) | (Y[u] - FY[u] > top);
    const float coverage =
        pick(outside, 0.0f, box_overlap(X[u], FX[u], x0, x1) * box_overlap(Y[u], FY[u], y0, y1));
    G[u] += coverage * (gray - G[u]);
  }
}

// A tile seam parallel to the runners.
AUMER_ROW_STAGE void seam(int lo, int hi, const float* __restrict X, const float* __restrict FX, float x0,
                          float x1, float gray, float* __restrict G) {
  for (int u = lo; u < hi; ++u)
    G[u] += box_overlap(X[u], FX[u], x0, x1) * (gray - G[u]);
}

AUMER_ROW_STAGE void tees(int lo, int hi, const float* __restrict Y, const float* __restrict FY,
                          const RowScene& s, float* __restrict G) {
  const float reach = 0.5f * (s.tee_period - 2.0f * s.tee_half);  // a footprint this wide meets two tees
  for (int u = lo; u < hi; ++u) {
    // Nearest tee by truncation after an offset that keeps Y/period positive (a corridor of ±10 km).
    const float k = float(int(Y[u] / s.tee_period + 16384.5f) - 16384);
    const bool near = (std::abs(Y[u] - k * s.tee_period) < s.tee_half + FY[u]) | (FY[u] > reach);
    const float coverage = pick(near, grid_overlap(Y[u], FY[u], 2.0f * s.tee_half, s.tee_period), 0.0f);
    G[u] += coverage * (s.tee_gray - G[u]);
  }
}

// Whether the tees stage can paint anything on a row: a footprint wide enough to meet two tees, or a tee
// line within the row's footprints (widened by a millimetre, so that the float tests of the stage, which this
// replaces by a skip when false, cannot disagree).
bool tee_within(const FootprintBounds& b, const RowScene& s) {
  if (!(b.fy_max <= 0.5f * (s.tee_period - 2.0f * s.tee_half))) return true;
  const double lo = double(b.y0) - s.tee_half - 1e-3, hi = double(b.y1) + s.tee_half + 1e-3;
  return std::floor(hi / s.tee_period) * s.tee_period >= lo;
}

AUMER_ROW_STAGE void runners(int lo, int hi, const float* __restrict X, const float* __restrict FX,
                             const RowScene& s, float* __restrict G) {
  const float left0 = -s.half_spacing - s.runner_half, left1 = -s.half_spacing + s.runner_half,
              right0 = s.half_spacing - s.runner_half, right1 = s.half_spacing + s.runner_half;
  for (int u = lo; u < hi; ++u) {
    const bool near = (std::abs(std::abs(X[u]) - s.half_spacing) < s.runner_half + FX[u]) |
                      (FX[u] > s.half_spacing - s.runner_half);
    const float both =
        std::min(1.0f, box_overlap(X[u], FX[u], left0, left1) + box_overlap(X[u], FX[u], right0, right1));
    G[u] += pick(near, both, 0.0f) * (s.runner_gray - G[u]);
  }
}

// shade_wall in single precision without libm, door frames below the lintel only, for pixels [lo, hi) of a
// row (rays rx, ry: the ray table's). The ray is summed as Eigen's R · (x, y, 1), which the per-pixel version
// used; each of its tests is a select here, the first of them (the floor) taking precedence as its early
// return did.
AUMER_ROW_STAGE void wall_shades(int lo, int hi, const float* __restrict rx, const float* __restrict ry,
                                 const RowWalls& w, float* __restrict WALL) {
  const Eigen::Matrix3f& R = w.rotation;
  for (int u = lo; u < hi; ++u) {
    const float wx = R(0, 0) * rx[u] + (R(0, 1) * ry[u] + R(0, 2));
    const float wy = R(1, 0) * rx[u] + (R(1, 1) * ry[u] + R(1, 2));
    const float wz = R(2, 0) * rx[u] + (R(2, 1) * ry[u] + R(2, 2));
    const float t = ((wx > 0 ? w.half_corridor : -w.half_corridor) - w.cam_x) / wx;
    const float z = t * wz;
    const float y = w.cam_y + t * wy;
    // The door cell by truncation after an offset (±10 km of corridor); out of range (no door there) → 0.
    const double cell = double(y) * w.per_door_spacing + 1e6;
    const double in_range = (cell >= 0.0) & (cell < 2e9) ? cell : 0.0;
    const float along = float(y - double(int(in_range) - 1000000) * w.door_spacing);
    float shade = pick((along < w.door_frame) | (along > w.door_width) | (z > 1.5f), w.door_frame_gray,
                       0.75f * w.wall_gray);
    shade = pick(along >= w.door_width + w.door_frame, w.wall_gray, shade);
    shade = pick((w.door_spacing <= 0) | (z >= 1.5f + w.door_frame), w.wall_gray, shade);
    shade = pick((t <= 0) | (z < -0.6f), w.floor_gray, shade);
    WALL[u] = pick(std::abs(wx) < 1e-6f, w.floor_gray, shade);
  }
}

// The image for pixels [lo, hi) of a row: the wall where the ray meets it (or the floor) first, a blend where
// the footprint reaches it, the ceiling elsewhere.
AUMER_ROW_STAGE void compose(int lo, int hi, const float* __restrict hx, const Row& row, float half_corridor,
                             float* __restrict out) {
  const float* __restrict X = row.x;
  const float* __restrict FX = row.fx;
  const float* __restrict G = row.gray;
  const float* __restrict WALL = row.wall;
  for (int u = lo; u < hi; ++u) {
    const float ax = std::abs(hx[u]);
    const bool wall_first = !(ax < 1e9f) | (ax - FX[u] >= half_corridor);
    const float inside = box_overlap(X[u], FX[u], -half_corridor, half_corridor);
    const float blend = inside * G[u] + (1.0f - inside) * WALL[u];
    out[u] = pick(wall_first, WALL[u], pick(ax + FX[u] > half_corridor, blend, G[u]));
  }
}

}  // namespace

CeilingRenderer::CeilingRenderer(const vision::CameraIntrinsics& camera, const CeilingScene& scene)
    : camera_(camera), scene_(scene) {
  scratch_.simulated_camera = true;
  const size_t n = size_t(camera.width) * camera.height;
  ray_x_.resize(n);
  ray_y_.resize(n);
  for (int v = 0; v < camera.height; ++v)
    for (int u = 0; u < camera.width; ++u) {
      const Eigen::Vector2d q = camera.pixel_to_normalized({double(u), double(v)});
      ray_x_[size_t(v) * camera.width + u] = float(q.x());
      ray_y_[size_t(v) * camera.width + u] = float(q.y());
    }
  // The panels and vents in the reference's drawing order: under ones first, then the lights (shade_ceiling).
  for (int pass = 0; pass < 2; ++pass)
    for (size_t k = 0; k < scene_.rects.size(); ++k)
      if ((scene_.rects[k].gray > 255.0) == (pass == 1)) rect_order_.push_back(int(k));
}

cv::Mat CeilingRenderer::render(const CameraPoseInWorld& pose, const SensorEffects& effects) {
  draw(pose, radiance_);
  return finish(radiance_, effects);
}

cv::Mat CeilingRenderer::finish(cv::Mat& radiance, const SensorEffects& effects) {
  return apply_sensor_effects(radiance, camera_, effects, scratch_);
}

void CeilingRenderer::draw(const CameraPoseInWorld& pose, cv::Mat& radiance) {
  const int W = camera_.width, H = camera_.height;
  const Eigen::Matrix3f R =
      vision::camera_rotation_in_world(pose.yaw_rad, pose.elevation_rad, pose.roll_rad).cast<float>();
  const float h = float(scene_.ceiling_above_camera_m), half_corridor = float(0.5 * scene_.corridor_width_m);
  const float cam_x = float(pose.x_m), cam_y = float(pose.y_m);
  hit_x_.create(H, W + 2, CV_32F);  // a column of padding either side (pass 2)
  hit_y_.create(H, W + 2, CV_32F);
  radiance.create(H, W, CV_32F);
  // Pass 1: where each pixel's ray meets the ceiling plane (NaN if it looks down or level). The ceiling is a
  // plane, so this is the homography pixel → ceiling, through the ray table (which holds the distortion).
  for (int v = 0; v < H; ++v) {
    float* hx = hit_x_.ptr<float>(v) + 1;
    float* hy = hit_y_.ptr<float>(v) + 1;
    ceiling_hits(W, &ray_x_[size_t(v) * W], &ray_y_[size_t(v) * W], R, h, cam_x, cam_y, hx, hy);
    hx[-1] = hx[0], hy[-1] = hy[0], hx[W] = hx[W - 1], hy[W] = hy[W - 1];
  }
  // Pass 2, a row at a time in stages over plain arrays (the functions above), which the compiler vectorises.
  const RowScene scene{float(0.5 * scene_.runner_spacing_m),
                       float(0.5 * scene_.runner_width_m),
                       float(scene_.runner_gray),
                       float(scene_.cross_tee_spacing_m),
                       float(0.5 * scene_.cross_tee_width_m),
                       float(scene_.cross_tee_gray),
                       float(scene_.tile_gray),
                       float(scene_.tile_texture_gray),
                       half_corridor,
                       half_corridor - 0.03f,
                       float(scene_.wall_ceiling_edge_gray)};
  const RowWalls walls{R,
                       cam_x,
                       cam_y,
                       half_corridor,
                       float(scene_.floor_gray),
                       float(scene_.wall_gray),
                       float(scene_.door_spacing_m),
                       float(scene_.door_width_m),
                       float(scene_.door_frame_width_m),
                       float(scene_.door_frame_gray),
                       1.0 / double(float(scene_.door_spacing_m))};
  row_x_.resize(size_t(W));
  row_y_.resize(size_t(W));
  row_fx_.resize(size_t(W));
  row_fy_.resize(size_t(W));
  row_gray_.resize(size_t(W));
  row_wall_.resize(size_t(W));
  row_cell_x_.resize(size_t(W));
  row_cell_y_.resize(size_t(W));
  Row row{row_x_.data(),    row_y_.data(),    row_fx_.data(),     row_fy_.data(),
          row_gray_.data(), row_wall_.data(), row_cell_x_.data(), row_cell_y_.data()};
  for (int v = 0; v < H; ++v) {
    const float* hx = hit_x_.ptr<float>(v) + 1;
    const float* hy = hit_y_.ptr<float>(v) + 1;
    footprints(W, hx, hy, hit_x_.ptr<float>(std::max(v - 1, 0)) + 1,
               hit_x_.ptr<float>(std::min(v + 1, H - 1)) + 1, hit_y_.ptr<float>(std::max(v - 1, 0)) + 1,
               hit_y_.ptr<float>(std::min(v + 1, H - 1)) + 1, row.x, row.y, row.fx, row.fy);
    // The stages run over the row's stretch of ceiling [lo, hi), outside which the ray meets the walls first.
    const RowSpans spans = row_spans(W, hx, row.fx, half_corridor);
    const int lo = spans.ceiling_lo, hi = spans.ceiling_hi;
    texture_cells(lo, hi, row.x, row.y, row.cell_x, row.cell_y);
    tile(lo, hi, row.cell_x, row.cell_y, scene, row.gray);
    strip(lo, hi, row.x, row.fx, scene, row.gray);
    const FootprintBounds bounds = footprint_bounds(lo, hi, row.x, row.y, row.fx, row.fy);
    // Only the rectangles some footprint of this row reaches; the per-pixel test is the reference's.
    for (int k : rect_order_) {
      const CeilingRect& r = scene_.rects[size_t(k)];
      if (bounds.x1 < r.x_min_m || bounds.x0 > r.x_max_m || bounds.y1 < r.y_min_m || bounds.y0 > r.y_max_m)
        continue;
      rectangle(lo, hi, row.x, row.y, row.fx, row.fy, r, row.gray);
    }
    for (double line_x : scene_.extra_parallel_lines_x_m)
      seam(lo, hi, row.x, row.fx, float(line_x - 0.5 * scene_.extra_line_width_m),
           float(line_x + 0.5 * scene_.extra_line_width_m), float(scene_.extra_line_gray), row.gray);
    if (scene.tee_period > 0 && tee_within(bounds, scene)) tees(lo, hi, row.y, row.fy, scene, row.gray);
    runners(lo, hi, row.x, row.fx, scene, row.gray);
    // The walls where the image needs them: outside [inner_lo, inner_hi), where no footprint reaches them,
    // and inside it too if some pixel there asks (a row that is not monotonic across the corridor).
    const float* rx = &ray_x_[size_t(v) * W];
    const float* ry = &ray_y_[size_t(v) * W];
    wall_shades(0, spans.inner_lo, rx, ry, walls, row.wall);
    wall_shades(spans.inner_hi, W, rx, ry, walls, row.wall);
    if (any_needs_wall(spans.inner_lo, spans.inner_hi, hx, row.fx, half_corridor))
      wall_shades(spans.inner_lo, spans.inner_hi, rx, ry, walls, row.wall);
    compose(0, W, hx, row, half_corridor, radiance.ptr<float>(v));
  }
}

}  // namespace aumer::sim
