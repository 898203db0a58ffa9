// Synthetic corridor-ceiling camera images: the test oracle of the estimator and the simulated camera of
// hal/. Ray casting per sub-pixel against a suspended ceiling (main runners, cross tees, light panels, vents,
// a cable tray), the corridor walls (door frames) and the floor, then the sensor effects of a real USB
// camera.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <cstdint>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "core/vision/camera_model.h"

namespace aumer::sim {

// An axis-aligned rectangle on the ceiling, world metres (X right, Y along the corridor).
struct CeilingRect {
  double x_min_m, x_max_m, y_min_m, y_max_m;
  double gray;  // 0–255 before exposure; light panels may exceed 255 (they saturate and bloom)
};

struct CeilingScene {
  double runner_spacing_m = 0.91;  // main runners at X = ±spacing/2 (CONVENTIONS.md, §7.2.1)
  double runner_width_m = 0.012;   // thesis T-bars; real ones are 12–30 mm
  double runner_gray = 28.0;  // dark enough for the thesis' 15 % threshold at nominal exposure (Fig. 6.4)
  double ceiling_above_camera_m = 2.006;  // §7.2.1
  double corridor_width_m = 2.0;          // walls at X = ±width/2
  double tile_gray = 205.0;
  double tile_texture_gray = 6.0;     // amplitude of the fissured-tile texture
  double cross_tee_spacing_m = 0.61;  // perpendicular tees every 2 ft along Y; 0 disables
  double cross_tee_width_m = 0.012;
  double cross_tee_gray = 70.0;
  std::vector<double> extra_parallel_lines_x_m;  // further tile seams parallel to the runners
  double extra_line_width_m = 0.008;
  double extra_line_gray = 120.0;
  std::vector<CeilingRect> rects;  // light panels, vents, signs, cable trays (later ones drawn on top)
  double wall_gray = 150.0;
  double wall_ceiling_edge_gray = 110.0;  // a shaded strip where wall meets ceiling
  double door_spacing_m = 4.0;            // door frames on both walls every … metres along Y; 0 disables
  double door_width_m = 0.9;
  double door_frame_width_m = 0.06;
  double door_frame_gray = 70.0;
  double floor_gray = 90.0;

  // A typical corridor: 600 × 1200 mm light panels between the runners every 2.44 m.
  static CeilingScene corridor();
  // The thesis' lab as §7.2.1 and §7.4 describe its images (the thesis gives no wall or door gray): walls
  // light enough (200; door leaves 150) that the listing's fixed threshold (im2bw at 0.55, 140 gray levels)
  // leaves the runners, tees, wall strips and the dark door frames (the artifact §7.4 names) as features.
  // The value was chosen for that threshold: the default scene's walls (150) and door leaves (112) sit on
  // either side of it, and its door leaves are what the listing trips over. No shadows, no lights.
  static CeilingScene thesis_lab();
};

// Camera pose for rendering (the mount applied: vision::camera_in_world).
using vision::CameraPoseInWorld;

// Sensor and optics effects applied after the ideal render.
struct SensorEffects {
  int supersampling = 4;            // n × n rays per pixel (area antialiasing)
  double exposure = 1.0;            // multiplies radiance
  double gain_offset = 0.0;         // added gray levels (black level)
  double gradient_per_width = 0.0;  // illumination gradient: factor 1 + g·(u − cx)/width
  double vignetting = 0.0;          // factor 1 − k·r², r = distance from centre / half diagonal
  double blur_sigma_px = 0.0;       // optics blur
  double motion_blur_px = 0.0;      // horizontal motion blur length
  double bloom_strength = 0.0;      // glow added around saturated areas
  double noise_sigma = 0.0;         // Gaussian sensor noise, gray levels
  int jpeg_quality = 0;             // 1–100 re-encodes as JPEG; 0 off
  std::uint64_t seed = 1;

  static SensorEffects clean();
  // What a real USB camera looks like (the simulated camera's defaults): noise ~3 gray levels, slight blur,
  // mild vignetting and blooming lights.
  static SensorEffects realistic();
};

// The simulated camera's looks, by name (`aumer sim --camera`, `camera.source: sim:NAME`, `aumer render
// --preset`): "realistic" (the lit corridor through a webcam's noise, blur and blooming), "clean" (the
// default scene, no sensor effects) or "lab" (thesis_lab(), no sensor effects). nullopt for any other name.
struct CameraLook {
  CeilingScene scene;
  SensorEffects effects;
};
std::optional<CameraLook> camera_look(const std::string& name);

// Renders an 8-bit gray image with the intrinsics' size and distortion: the reference renderer, n × n rays
// per pixel (SensorEffects::supersampling).
cv::Mat render_ceiling(const vision::CameraIntrinsics& camera, const CameraPoseInWorld& pose,
                       const CeilingScene& scene, const SensorEffects& effects);

// Buffers reused from frame to frame by apply_sensor_effects (large ones would otherwise be mapped and
// unmapped by the allocator every frame).
struct EffectsScratch {
  cv::Mat glow, small, noise, filtered;
  // The simulated camera's cheaper ways (CeilingRenderer sets it): its noise a window, at an offset drawn
  // from the frame's seed, of one bank of unit Gaussian noise (twice the image's size) drawn once; the gain
  // (exposure, vignetting, gradient) computed whole before it multiplies, and skipped when it is 1; the
  // blur's kernel cut at ±2.5 σ. Off (the reference renderer's way): every frame draws its own noise from its
  // seed, the gain's factors multiply one by one and the kernel reaches ±4 σ.
  bool simulated_camera = false;
  cv::Mat noise_bank;
  std::vector<float> column_du, column_slope;  // the gain's per-column terms (u − cx, 1 + gradient·du)
};

// The simulated camera's renderer: one ray per pixel with analytic area antialiasing — each pixel's
// footprint on the ceiling is a box whose overlap with runners, tees and panels is computed exactly — and
// the ray table (with the lens distortion) computed once. Each row is shaded in stages over plain arrays that
// the compiler vectorises (AVX2 where the processor has it), painting every feature with a coverage that is
// exactly zero where it does not reach a footprint; the image is the same, bit for bit, as shading pixel by
// pixel with a branch per feature. Its sensor effects are the simulated camera's (EffectsScratch). Keeps
// buffers: one instance per thread, or one thread for draw() and one for finish().
class CeilingRenderer {
 public:
  CeilingRenderer(const vision::CameraIntrinsics& camera, const CeilingScene& scene);
  const vision::CameraIntrinsics& camera() const { return camera_; }
  const CeilingScene& scene() const { return scene_; }
  // The image at `pose` with the sensor effects: draw() into a buffer kept, then finish() it.
  cv::Mat render(const CameraPoseInWorld& pose, const SensorEffects& effects);
  // The two halves of render, for a camera that draws frames on one thread and finishes them on another:
  // draw() the scene's radiance into `radiance` (CV_32F), then finish() it with the sensor effects (it may
  // take the radiance's buffer). They share no buffer, so one frame may be drawn while another is finished.
  void draw(const CameraPoseInWorld& pose, cv::Mat& radiance);
  cv::Mat finish(cv::Mat& radiance, const SensorEffects& effects);

 private:
  vision::CameraIntrinsics camera_;
  CeilingScene scene_;
  std::vector<float> ray_x_, ray_y_;  // normalised undistorted direction of each pixel centre
  std::vector<int> rect_order_;       // the scene's rectangles in the reference's drawing order
  cv::Mat radiance_, hit_x_, hit_y_;
  std::vector<int> row_cell_x_, row_cell_y_;  // one row's texture cells
  std::vector<float> row_x_, row_y_, row_fx_, row_fy_, row_gray_,
      row_wall_;  // one row's hits, footprints, grays
  EffectsScratch scratch_;
};

// Exposure, vignetting, gradient, bloom, blur, noise and JPEG on a float radiance image → a new 8-bit image.
cv::Mat apply_sensor_effects(cv::Mat& radiance, const vision::CameraIntrinsics& camera,
                             const SensorEffects& effects, EffectsScratch& scratch);

}  // namespace aumer::sim
