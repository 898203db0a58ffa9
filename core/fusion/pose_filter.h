// The team's estimator (`ekf` in aumer sim): an extended Kalman filter on (x, y, θ) that propagates with the
// encoder odometry increments and corrects with the vision heading and lateral position, each applied at its
// frame's capture time although it arrives later (the filter rewinds to the capture, updates and replays the
// odometry since), with χ² gating of outliers and a covariance the console can show.
//
// The gate alone trusted the odometry for ever: a robot lifted and set down 30 cm aside, or turned 10° by
// hand, had every frame after gated, and its pose stayed where the wheels said with σ 1 mm (engine test,
// before this). So a run of gated frames that agree with each other restarts the filter from them: the first
// one starts a second track (the first's odometry, x and θ from the frame at its capture, y's σ grown, as a
// robot moved by hand may have moved along the corridor too), the next ones must pass that track's own gate,
// and `relocalise_frames` of them over `relocalise_after_s` replace the first track. A frame the second track
// gates too (an outlier) is left out of the run, which starts again only when such frames outnumber half of
// its own; outliers that disagree with each other never move the pose. Nor does a camera whose error grows
// (a bracket turning slowly: its frames pass the second track's gate one by one, each a little further off,
// and the filter followed them to a roll of 1.47° where the gate alone had stopped at 0.68°): the run's
// frames, against its first carried on by the odometry alone, must show no trend (a least-squares slope)
// beyond the odometry's own error and what the frames' scatter about the line leaves unknown, or the run
// starts again; and it goes on until that scatter leaves little unknown (run_steady).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <deque>
#include <optional>
#include <vector>

namespace aumer::fusion {

struct PoseFilterSettings {
  // Random odometry errors accumulate as random walks: the variance grows with the distance travelled and the
  // angle turned, whatever the step size (σ ∝ √d). Constants are σ after one metre or one radian.
  double distance_noise_per_sqrt_m = 0.01;   // σ of travel after 1 m (wheel radius, slip), m
  double heading_noise_per_sqrt_m = 0.006;   // σ of heading after 1 m of travel (radius mismatch, slip), rad
  double heading_noise_per_sqrt_rad = 0.01;  // σ of heading after 1 rad turned (wheelbase error), rad
  double turn_bias_sigma_per_m =
      0.01;  // prior σ of the systematic turn, rad per metre (0.4 % radius mismatch)
  double turn_bias_walk_per_m = 2e-4;        // how fast that bias may change, rad/m per √m
  double vision_heading_sigma_rad = 0.0035;  // 0.2°
  double vision_lateral_sigma_m = 0.005;
  double gate_chi2 = 13.8;  // 2 dof, 99.9 %
  // How late a measurement may arrive: beyond the 5 s `aumer sim --latency` allows (at 3 s, a latency of
  // 3.05 s had every frame dropped).
  double history_s = 6.0;
  // Gated frames that agree with each other, this many over this long (capture to capture), restart the
  // filter from them: 5 frames at the thesis' 2 Hz camera span 2 s; at 30 Hz the 2 s are what counts. Two
  // seconds, because a slope needs them: at 1 s a camera drifting 9 mm/s passed at 2 Hz, and at 30 Hz with a
  // webcam's noise (review). Autonomous driving slows meanwhile, and stops at its own limit
  // (features_stop_s, 2 s past the camera's period and latency), so the robot waits where it stands.
  int relocalise_frames = 5;
  double relocalise_after_s = 2.0;
};

struct FilterState {
  std::uint64_t stamp_us = 0;
  Eigen::Vector4d mean{0, 0, 0, 0};  // x, y, θ, systematic turn per metre of travel
  Eigen::Matrix4d covariance = Eigen::Matrix4d::Identity() * 1e-4;
};

class PoseFilter {
 public:
  explicit PoseFilter(const PoseFilterSettings& settings = {}) : settings_(settings) {}
  // Starts from a pose (x, y, θ) and its covariance; the turn bias starts at zero with its prior.
  void reset(std::uint64_t stamp_us, const Eigen::Vector3d& pose, const Eigen::Matrix3d& covariance);

  // Odometry increment over (previous stamp, stamp_us]: travel of the axle midpoint and heading change.
  void predict(std::uint64_t stamp_us, double travel_m, double turn_rad);

  // kRelocalised: the frame completed a run of gated frames that agree with each other, and the filter now
  // rests on them (relocalised(), last_jump()).
  enum class Update { kApplied, kGated, kTooOld, kRelocalised };
  // Vision heading and lateral position of the vehicle, captured at `capture_us` (≤ the latest stamp).
  Update correct(std::uint64_t capture_us, double heading_rad, double lateral_m);

  const FilterState& state() const { return track_.states.back(); }
  const PoseFilterSettings& settings() const { return settings_; }
  std::uint32_t gated() const { return gated_; }
  // Times a run of agreeing gated frames restarted the filter, and the last restart's change of (x, y, θ).
  std::uint32_t relocalised() const { return relocalised_; }
  const Eigen::Vector3d& last_jump() const { return last_jump_; }
  // While the last frame was gated: the capture time of the first frame of the present run of agreeing gated
  // frames, and how many there are so far (0 when the last frame was taken).
  std::uint64_t disputed_since_us() const { return candidate_ ? candidate_first_capture_us_ : 0; }
  int disputing_frames() const { return candidate_ ? candidate_frames_ : 0; }
  // The present run's frame, as far from the filter as it is (x and θ at its capture): what the operator is
  // told while the frames are in dispute.
  const Eigen::Vector2d& dispute() const { return dispute_; }

 private:
  struct Step {
    FilterState after;
    double travel_m, turn_rad;
  };
  // States and the odometry steps between them; states[i + 1] follows steps[i].
  struct Track {
    std::deque<Step> steps;
    std::deque<FilterState> states{FilterState{}};
  };
  static void propagate(FilterState& s, std::uint64_t stamp_us, double travel_m, double turn_rad,
                        const PoseFilterSettings& settings);
  void predict(Track& track, std::uint64_t stamp_us, double travel_m, double turn_rad) const;
  // The index of the last state at or before `capture_us`; false when the capture is older than the history.
  static bool state_at(const Track& track, std::uint64_t capture_us, size_t& index);
  void replay_from(Track& track, size_t index) const;
  Update correct(Track& track, std::uint64_t capture_us, double heading_rad, double lateral_m) const;
  // x and θ at the capture set to the frame's (variances the frame's own, uncorrelated); y and the turn bias
  // kept, as the wheels are the same; the odometry since replayed.
  void restart_at(Track& track, std::uint64_t capture_us, double heading_rad, double lateral_m) const;
  PoseFilterSettings settings_;
  Track track_;
  std::optional<Track> candidate_;              // started by a gated frame
  std::optional<Track> origin_;                 // the run's first frame, carried on by the odometry alone
  std::vector<Eigen::Vector2d> run_residuals_;  // each frame of the run (θ, x) against origin_
  std::vector<std::uint64_t> run_captures_us_;
  void start_run(std::uint64_t capture_us, double heading_rad, double lateral_m);
  enum class Steadiness { kSteady, kDrifting, kUndecided };
  Steadiness run_steady() const;
  std::uint64_t candidate_first_capture_us_ = 0;
  int candidate_frames_ = 0, candidate_misses_ = 0;  // frames of the run, and frames its track gated
  Eigen::Vector2d dispute_{0, 0};
  std::uint32_t gated_ = 0, relocalised_ = 0;
  Eigen::Vector3d last_jump_{0, 0, 0};
};

}  // namespace aumer::fusion
