// See sim_experiment.h.
#include "app/sim/sim_experiment.h"

#include <cmath>

namespace aumer::app {

FusionRecorder::FusionRecorder(const odometry::OdometryGeometry& geometry, const vision::VehiclePose& start,
                               double lateral_target_m)
    : start_y_m_(start.y_m), lateral_target_m_(lateral_target_m), previous_y_m_(start.y_m) {
  using odometry::VisionUse;
  struct Row {
    const char* name;
    bool from_encoders;
    VisionUse use;
  };
  constexpr Row kRows[] = {{"enc", true, VisionUse::kNone},
                           {"enc_heading", true, VisionUse::kHeading},
                           {"enc_heading_lateral", true, VisionUse::kHeadingAndLateral},
                           {"vel", false, VisionUse::kNone},
                           {"vel_heading", false, VisionUse::kHeading},
                           {"vel_heading_lateral", false, VisionUse::kHeadingAndLateral}};
  for (const Row& row : kRows) {
    schemes_.emplace_back(row.name, row.from_encoders, row.use, geometry, odometry::VisionTime::kArrival);
    at_capture_.emplace_back(row.name, row.from_encoders, row.use, geometry, odometry::VisionTime::kCapture);
  }
  // The thesis' schemes start from the known start pose (its runs began on the line).
  for (auto* set : {&schemes_, &at_capture_})
    for (auto& scheme : *set)
      scheme.reset({start.x_m, start.y_m, start.heading_rad});
  scheme_J_m2_.assign(schemes_.size(), 0.0);
  at_capture_J_m2_.assign(schemes_.size(), 0.0);
  thesis_filtered_.assign(schemes_.size(), {start.x_m, start.y_m});
  thesis_scheme_J_m2_.assign(schemes_.size(), 0.0);
}

void FusionRecorder::observe(const EngineSnapshot& s, const vision::VehiclePose& truth) {
  if (s.telemetry && s.telemetry->stamp_us != last_telemetry_stamp_us_) {
    const hal::MotorTelemetry& t = *s.telemetry;
    const double dt_s = last_telemetry_stamp_us_ ? (t.stamp_us - last_telemetry_stamp_us_) * 1e-6 : 0.0;
    last_telemetry_stamp_us_ = t.stamp_us;
    for (auto* set : {&schemes_, &at_capture_})
      for (auto& scheme : *set)
        scheme.on_telemetry(t.left_counts, t.right_counts, t.left_speed_mradps * 1e-3,
                            t.right_speed_mradps * 1e-3, dt_s, t.stamp_us);
    // The thesis' J: one filtered sample per odometry sample, over the estimated Δy.
    constexpr double a = kThesisFilterAlpha;
    for (std::size_t i = 0; i < schemes_.size(); ++i) {
      Filtered& f = thesis_filtered_[i];
      const double previous_y_m = f.y_m;
      f.x_m = a * f.x_m + (1 - a) * schemes_[i].pose().x_m;
      f.y_m = a * f.y_m + (1 - a) * schemes_[i].pose().y_m;
      thesis_scheme_J_m2_[i] += std::abs(f.x_m - truth.x_m) * std::abs(f.y_m - previous_y_m);
    }
  }
  if (s.estimate && s.frame_sequence != last_frame_sequence_) {
    last_frame_sequence_ = s.frame_sequence;
    if (s.estimate->ok) ++vision_poses_;
    if (s.estimate->ok)
      for (auto* set : {&schemes_, &at_capture_})
        for (auto& scheme : *set)
          scheme.on_vision(s.estimate->heading_rad, s.estimate->lateral_m, s.frame_capture_us);
  }
  // eq. 7.1: ∫|x_est − x_true| dy.
  const double dy = std::abs(truth.y_m - previous_y_m_);
  previous_y_m_ = truth.y_m;
  distance_m_ += dy;
  for (std::size_t i = 0; i < schemes_.size(); ++i) {
    scheme_J_m2_[i] += std::abs(schemes_[i].pose().x_m - truth.x_m) * dy;
    at_capture_J_m2_[i] += std::abs(at_capture_[i].pose().x_m - truth.x_m) * dy;
  }
  if (s.pose_known) {
    filter_J_m2_ += std::abs(s.pose.x_m - truth.x_m) * dy;
    filter_seen_ = true;
  }
  tracking_J_m2_ += std::abs(truth.x_m - lateral_target_m_) * dy;
  max_abs_heading_rad_ = std::max(max_abs_heading_rad_, std::abs(truth.heading_rad));
  if (truth.y_m - start_y_m_ >= 3.0) {
    settled_heading_sq_ += truth.heading_rad * truth.heading_rad;
    settled_lateral_sq_ += (truth.x_m - lateral_target_m_) * (truth.x_m - lateral_target_m_);
    ++settled_samples_;
    settled_to_y_m_ = truth.y_m;
  }
}

// Over a metre at least: `--distance 3` gave a heading RMS over its last 1.6 mm (integrator tryout), a figure
// with nothing behind it.
bool FusionRecorder::settled_long_enough() const {
  constexpr double kMinSettledM = 1.0;
  // From the 3 m mark, not from the first sample past it (review: --distance 4 ended 1.0002 m past the
  // mark and 0.9986 m past that sample, and got none).
  return settled_samples_ && settled_to_y_m_ - (start_y_m_ + 3.0) >= kMinSettledM;
}

std::optional<double> FusionRecorder::heading_rms_after_3m_rad() const {
  if (!settled_long_enough()) return std::nullopt;
  return std::sqrt(settled_heading_sq_ / settled_samples_);
}

std::optional<double> FusionRecorder::lateral_rms_after_3m_m() const {
  if (!settled_long_enough()) return std::nullopt;
  return std::sqrt(settled_lateral_sq_ / settled_samples_);
}

std::optional<double> FusionRecorder::filter_J_m2() const {
  if (!filter_seen_ || distance_m_ <= 0) return std::nullopt;
  return filter_J_m2_;
}

std::optional<double> FusionRecorder::with_data(std::size_t i, double j_m2) const {
  if (distance_m_ <= 0) return std::nullopt;
  if (schemes_[i].vision_use() != odometry::VisionUse::kNone && vision_poses_ == 0) return std::nullopt;
  return j_m2;
}

}  // namespace aumer::app
