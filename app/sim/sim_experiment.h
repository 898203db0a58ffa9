// The chapter-7 experiment as an observer of the engine (thesis §7.3): the six fusion schemes of Tables
// 7.1–7.2 fed the telemetry and the frame estimates the engine published, the engine's own filter, and J of
// eq. 7.1 for each against the world's true pose. It steers nothing: the engine drives, this records.
#pragma once

#include <cstdint>
#include <optional>
#include <vector>

#include "app/engine/engine.h"
#include "core/odometry/odometry.h"
#include "core/vision/camera_model.h"

namespace aumer::app {

class FusionRecorder {
 public:
  FusionRecorder(const odometry::OdometryGeometry& geometry, const vision::VehiclePose& start,
                 double lateral_target_m);
  // After each engine step, with the world's true pose at that time.
  void observe(const EngineSnapshot& s, const vision::VehiclePose& truth);

  const std::vector<odometry::FusionScheme>& schemes() const { return schemes_; }
  // Every J below is over data it had: none when the robot did not move (an integral over no distance is 0,
  // not a score), and none for a scheme that uses vision when no frame gave a pose (integrator tryout: a run
  // refused every frame and printed J 0.0 for all six schemes).
  // J (eq. 7.1, ∫|x_est − x_true| dy, m²) of schemes()[i].
  std::optional<double> scheme_J_m2(std::size_t i) const { return with_data(i, scheme_J_m2_[i]); }
  // J of the same schemes with each vision pose put at its frame's capture time and the odometry since
  // carried onto it (odometry::VisionTime::kCapture), as the engine's filter takes frames: scheme_J_m2() is
  // the thesis' (each pose taking effect when computed, as its log stamped it), so the filter's lead over it
  // is partly the camera's latency.
  std::optional<double> at_capture_J_m2(std::size_t i) const { return with_data(i, at_capture_J_m2_[i]); }
  // The engine's filter: J over the part of the run where it had a pose (none without a single frame).
  std::optional<double> filter_J_m2() const;
  // J as the thesis computed it (§7.2.3, §7.3.1): each scheme's pose low-pass filtered at every odometry
  // sample, x_f ← α·x_f + (1 − α)·x (the thesis' constants ranged over 0.6–0.7; the middle is used), and
  // integrated over the scheme's own estimated Δy ("dy the estimated longitudinal displacement"), not the
  // true one. In schemes() order.
  static constexpr double kThesisFilterAlpha = 0.65;
  std::optional<double> thesis_scheme_J_m2(std::size_t i) const {
    return with_data(i, thesis_scheme_J_m2_[i]);
  }
  // ∫|x_true − lateral target| dy; none over no distance.
  std::optional<double> tracking_J_m2() const {
    return distance_m_ > 0 ? std::optional<double>(tracking_J_m2_) : std::nullopt;
  }
  std::size_t vision_poses() const { return vision_poses_; }  // frames that gave the schemes a pose
  double max_abs_heading_rad() const { return max_abs_heading_rad_; }
  // How well it settled: the true heading and lateral error (from the target) RMS after the first 3 m
  // (issue 16's measure); nullopt when the run did not go on for at least a metre beyond them.
  std::optional<double> heading_rms_after_3m_rad() const;
  std::optional<double> lateral_rms_after_3m_m() const;

 private:
  bool settled_long_enough() const;
  std::optional<double> with_data(std::size_t i, double j_m2) const;
  double distance_m_ = 0.0;  // ∫|dy| of the true pose
  std::size_t vision_poses_ = 0;
  std::vector<odometry::FusionScheme> schemes_;
  std::vector<double> scheme_J_m2_;
  std::vector<odometry::FusionScheme> at_capture_;
  std::vector<double> at_capture_J_m2_;
  struct Filtered {
    double x_m, y_m;
  };
  std::vector<Filtered> thesis_filtered_;
  std::vector<double> thesis_scheme_J_m2_;
  double filter_J_m2_ = 0.0;
  bool filter_seen_ = false;
  double tracking_J_m2_ = 0.0, max_abs_heading_rad_ = 0.0;
  double start_y_m_;
  double settled_heading_sq_ = 0.0, settled_lateral_sq_ = 0.0;
  std::uint64_t settled_samples_ = 0;
  double settled_to_y_m_ = 0.0;  // where those samples end
  double lateral_target_m_;
  double previous_y_m_;
  std::uint64_t last_telemetry_stamp_us_ = 0, last_frame_sequence_ = ~0ull;
};

}  // namespace aumer::app
