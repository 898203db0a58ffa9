// Delayed-measurement EKF; see pose_filter.h.
#include "core/fusion/pose_filter.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

namespace aumer::fusion {

void PoseFilter::reset(std::uint64_t stamp_us, const Eigen::Vector3d& pose,
                       const Eigen::Matrix3d& covariance) {
  track_ = Track{};
  candidate_.reset();
  origin_.reset();
  FilterState& s = track_.states.front();
  s.stamp_us = stamp_us;
  s.mean << pose, 0.0;
  s.covariance.setZero();
  s.covariance.topLeftCorner<3, 3>() = covariance;
  s.covariance(3, 3) = settings_.turn_bias_sigma_per_m * settings_.turn_bias_sigma_per_m;
}

void PoseFilter::propagate(FilterState& s, std::uint64_t stamp_us, double travel_m, double turn_rad,
                           const PoseFilterSettings& settings) {
  // Motion model of eqs. 4.87–4.92 on the mid-step heading (θ from Y_w: velocity (−sin θ, cos θ)), the
  // odometry's turn corrected by the learnt bias: Δθ = Δθ_odo + b·ΔU.
  const double turn = turn_rad + s.mean(3) * travel_m;
  const double mid = s.mean(2) + 0.5 * turn;
  const double sm = std::sin(mid), cm = std::cos(mid);
  s.mean.head<3>() += Eigen::Vector3d(-travel_m * sm, travel_m * cm, turn);
  s.mean(2) = std::remainder(s.mean(2), 2 * M_PI);
  Eigen::Matrix4d F = Eigen::Matrix4d::Identity();
  F(0, 2) = -travel_m * cm;
  F(1, 2) = -travel_m * sm;
  F(0, 3) = -travel_m * cm * 0.5 * travel_m;
  F(1, 3) = -travel_m * sm * 0.5 * travel_m;
  F(2, 3) = travel_m;
  Eigen::Matrix<double, 4, 3> G;  // d(state)/d(travel, turn, bias walk)
  G << -sm, -0.5 * travel_m * cm, 0, cm, -0.5 * travel_m * sm, 0, 0, 1, 0, 0, 0, 1;
  const double d = std::abs(travel_m);
  // Variances add per step in proportion to the step (a random walk), so 1000 steps of 1 mm grow the
  // uncertainty as one step of 1 m does; σ ∝ d per step would shrink to nothing as the steps get finer.
  const double var_travel = settings.distance_noise_per_sqrt_m * settings.distance_noise_per_sqrt_m * d;
  const double var_turn =
      settings.heading_noise_per_sqrt_m * settings.heading_noise_per_sqrt_m * d +
      settings.heading_noise_per_sqrt_rad * settings.heading_noise_per_sqrt_rad * std::abs(turn_rad);
  const double sigma_walk = settings.turn_bias_walk_per_m * std::sqrt(d);
  const Eigen::Matrix3d N =
      Eigen::Vector3d(var_travel + 1e-12, var_turn + 1e-12, sigma_walk * sigma_walk).asDiagonal();
  s.covariance = F * s.covariance * F.transpose() + G * N * G.transpose();
  s.stamp_us = stamp_us;
}

void PoseFilter::predict(Track& track, std::uint64_t stamp_us, double travel_m, double turn_rad) const {
  FilterState next = track.states.back();
  propagate(next, stamp_us, travel_m, turn_rad, settings_);
  track.states.push_back(next);
  track.steps.push_back({next, travel_m, turn_rad});
  const auto keep_us = static_cast<std::uint64_t>(settings_.history_s * 1e6);
  while (track.states.size() > 2 && track.states.back().stamp_us - track.states.front().stamp_us > keep_us) {
    track.states.pop_front();
    track.steps.pop_front();
  }
}

void PoseFilter::predict(std::uint64_t stamp_us, double travel_m, double turn_rad) {
  predict(track_, stamp_us, travel_m, turn_rad);
  if (candidate_) predict(*candidate_, stamp_us, travel_m, turn_rad);
  if (origin_) predict(*origin_, stamp_us, travel_m, turn_rad);
}

bool PoseFilter::state_at(const Track& track, std::uint64_t capture_us, size_t& index) {
  if (capture_us < track.states.front().stamp_us) return false;
  index = track.states.size() - 1;
  while (index > 0 && track.states[index].stamp_us > capture_us)
    --index;
  return true;
}

void PoseFilter::replay_from(Track& track, size_t index) const {
  for (size_t i = index; i + 1 < track.states.size(); ++i) {
    FilterState next = track.states[i];
    propagate(next, track.states[i + 1].stamp_us, track.steps[i].travel_m, track.steps[i].turn_rad,
              settings_);
    track.states[i + 1] = next;
  }
}

PoseFilter::Update PoseFilter::correct(Track& track, std::uint64_t capture_us, double heading_rad,
                                       double lateral_m) const {
  size_t index = 0;
  if (!state_at(track, capture_us, index)) return Update::kTooOld;
  FilterState s = track.states[index];
  // z = (θ, x): H picks the heading and the lateral position.
  Eigen::Matrix<double, 2, 4> H;
  H << 0, 0, 1, 0, 1, 0, 0, 0;
  Eigen::Vector2d innovation(std::remainder(heading_rad - s.mean(2), 2 * M_PI), lateral_m - s.mean(0));
  const Eigen::Matrix2d R = Eigen::Vector2d(std::pow(settings_.vision_heading_sigma_rad, 2),
                                            std::pow(settings_.vision_lateral_sigma_m, 2))
                                .asDiagonal();
  const Eigen::Matrix2d S = H * s.covariance * H.transpose() + R;
  const double mahalanobis = innovation.dot(S.ldlt().solve(innovation));
  if (mahalanobis > settings_.gate_chi2) return Update::kGated;
  const Eigen::Matrix<double, 4, 2> K = s.covariance * H.transpose() * S.inverse();
  s.mean += K * innovation;
  s.mean(2) = std::remainder(s.mean(2), 2 * M_PI);
  // Joseph form keeps the covariance symmetric and positive.
  const Eigen::Matrix4d I_KH = Eigen::Matrix4d::Identity() - K * H;
  s.covariance = I_KH * s.covariance * I_KH.transpose() + K * R * K.transpose();
  // Replay the odometry recorded since the capture.
  track.states[index] = s;
  replay_from(track, index);
  return Update::kApplied;
}

void PoseFilter::restart_at(Track& track, std::uint64_t capture_us, double heading_rad,
                            double lateral_m) const {
  size_t index = 0;
  if (!state_at(track, capture_us, index)) return;
  FilterState& s = track.states[index];
  const double moved_across_m = std::abs(lateral_m - s.mean(0));
  s.mean(0) = lateral_m;
  s.mean(2) = std::remainder(heading_rad, 2 * M_PI);
  for (int k : {0, 2}) {
    s.covariance.row(k).setZero();
    s.covariance.col(k).setZero();
  }
  s.covariance(0, 0) = std::pow(settings_.vision_lateral_sigma_m, 2);
  s.covariance(2, 2) = std::pow(settings_.vision_heading_sigma_rad, 2);
  // Vision cannot see y, and a robot moved by hand may have moved along the corridor as far as across it:
  // its σ grows by the move across, 0.1 m at least (review: y kept the odometry's σ of millimetres).
  const double across_m = std::max(moved_across_m, 0.1);
  s.covariance(1, 1) += across_m * across_m;
  replay_from(track, index);
}

void PoseFilter::start_run(std::uint64_t capture_us, double heading_rad, double lateral_m) {
  candidate_ = track_;
  restart_at(*candidate_, capture_us, heading_rad, lateral_m);
  origin_ = candidate_;
  candidate_first_capture_us_ = capture_us;
  candidate_frames_ = 1;
  candidate_misses_ = 0;
  run_residuals_.assign(1, Eigen::Vector2d::Zero());
  run_captures_us_.assign(1, capture_us);
}

PoseFilter::Steadiness PoseFilter::run_steady() const {
  // A least-squares line through the run's residuals (θ, x against its first frame carried on by the
  // odometry), each component on its own. A robot moved by hand gives a step and then no slope but the
  // odometry's own error and the first frame's (0.2° of heading is 0.8 mm of x a second at 0.23 m/s):
  // kSteadyRate allows that much, and 4 σ of the slope, from the scatter about the line, what the frames'
  // noise leaves unknown. (Scatter about the halves' means, as first written, grew with the drift itself: a
  // linear drift always passed at 2 Hz, review.) A bracket turning at 0.25°/s drifted 9 mm of x a second.
  const size_t n = run_residuals_.size();
  if (n < 3) return Steadiness::kUndecided;
  double mean_t = 0;
  for (const std::uint64_t t : run_captures_us_)
    mean_t += (t - run_captures_us_.front()) * 1e-6;
  mean_t /= double(n);
  Eigen::Vector2d mean_r = Eigen::Vector2d::Zero();
  for (const Eigen::Vector2d& r : run_residuals_)
    mean_r += r;
  mean_r /= double(n);
  double stt = 0;
  Eigen::Vector2d str = Eigen::Vector2d::Zero();
  for (size_t i = 0; i < n; ++i) {
    const double dt = (run_captures_us_[i] - run_captures_us_.front()) * 1e-6 - mean_t;
    stt += dt * dt;
    str += dt * (run_residuals_[i] - mean_r);
  }
  if (stt <= 0) return Steadiness::kUndecided;
  const Eigen::Vector2d slope = str / stt;  // per second
  Eigen::Vector2d squares = Eigen::Vector2d::Zero();
  for (size_t i = 0; i < n; ++i) {
    const double dt = (run_captures_us_[i] - run_captures_us_.front()) * 1e-6 - mean_t;
    squares += (run_residuals_[i] - mean_r - slope * dt).cwiseAbs2();
  }
  const Eigen::Vector2d slope_sigma = (squares / double(n - 2) / stt).cwiseSqrt();
  const Eigen::Vector2d kSteadyRate(0.2 * M_PI / 180, 0.002);  // rad/s, m/s
  if ((slope.cwiseAbs().array() > (kSteadyRate + 4 * slope_sigma).array()).any())
    return Steadiness::kDrifting;
  // Until the slope is known to 0.2°/s and 5 mm/s (4 σ) the run goes on: a noisy camera at 2 Hz needs about
  // 4.5 s to tell a drift of 9 mm/s from a step; a clean one, the 2 s (review: at 2 Hz with σ 5 mm, 5 frames
  // left 13 mm/s unknown).
  const Eigen::Vector2d kKnownRate(0.2 * M_PI / 180, 0.005);
  return ((4 * slope_sigma).array() <= kKnownRate.array()).all() ? Steadiness::kSteady
                                                                 : Steadiness::kUndecided;
}

PoseFilter::Update PoseFilter::correct(std::uint64_t capture_us, double heading_rad, double lateral_m) {
  const Update update = correct(track_, capture_us, heading_rad, lateral_m);
  if (update == Update::kApplied) {
    candidate_.reset();  // the filter agrees with the camera again
    origin_.reset();
  }
  if (update != Update::kGated) return update;
  size_t at = 0;
  const Update in_run = candidate_ && state_at(*origin_, capture_us, at)
                            ? correct(*candidate_, capture_us, heading_rad, lateral_m)
                            : Update::kTooOld;
  if (in_run == Update::kApplied) {
    ++candidate_frames_;
    const FilterState& carried = origin_->states[at];
    run_residuals_.emplace_back(std::remainder(heading_rad - carried.mean(2), 2 * M_PI),
                                lateral_m - carried.mean(0));
    run_captures_us_.push_back(capture_us);
  } else if (in_run == Update::kGated && 2 * (candidate_misses_ + 1) <= candidate_frames_) {
    // An outlier within the run: left out of it (review: one frame in 31 at 30 Hz restarted it, and with
    // 10 % outliers a robot moved by hand was still not found after 9 s).
    ++candidate_misses_;
  } else {
    // The first gated frame, or one that disagrees with a run it outnumbers: a new run starts from it.
    start_run(capture_us, heading_rad, lateral_m);
  }
  size_t index = 0;
  if (state_at(track_, capture_us, index))
    dispute_ = {lateral_m - track_.states[index].mean(0),
                std::remainder(heading_rad - track_.states[index].mean(2), 2 * M_PI)};
  if (candidate_frames_ >= settings_.relocalise_frames &&
      capture_us >= candidate_first_capture_us_ + std::uint64_t(settings_.relocalise_after_s * 1e6)) {
    const Steadiness steadiness = run_steady();
    if (steadiness == Steadiness::kDrifting) {
      start_run(capture_us, heading_rad, lateral_m);  // a camera drifting off, not a robot moved
    } else if (steadiness == Steadiness::kSteady) {
      last_jump_ = candidate_->states.back().mean.head<3>() - track_.states.back().mean.head<3>();
      last_jump_(2) = std::remainder(last_jump_(2), 2 * M_PI);
      track_ = std::move(*candidate_);
      candidate_.reset();
      origin_.reset();
      ++relocalised_;
      return Update::kRelocalised;
    }
  }
  ++gated_;
  return Update::kGated;
}

}  // namespace aumer::fusion
