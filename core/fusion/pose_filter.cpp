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
  s.mean(0) = lateral_m;
  s.mean(2) = std::remainder(heading_rad, 2 * M_PI);
  for (int k : {0, 2}) {
    s.covariance.row(k).setZero();
    s.covariance.col(k).setZero();
  }
  s.covariance(0, 0) = std::pow(settings_.vision_lateral_sigma_m, 2);
  s.covariance(2, 2) = std::pow(settings_.vision_heading_sigma_rad, 2);
  replay_from(track, index);
}

void PoseFilter::start_run(std::uint64_t capture_us, double heading_rad, double lateral_m) {
  candidate_ = track_;
  restart_at(*candidate_, capture_us, heading_rad, lateral_m);
  origin_ = candidate_;
  candidate_first_capture_us_ = capture_us;
  candidate_frames_ = 1;
  run_residuals_.assign(1, Eigen::Vector2d::Zero());
  run_captures_us_.assign(1, capture_us);
}

bool PoseFilter::run_steady() const {
  // The means of the run's two halves (θ, x against its first frame carried on by the odometry), and the
  // scatter about them. A robot moved by hand gives a step and then no trend but the odometry's own error and
  // the first frame's (0.2° of heading is 0.8 mm of x a second at 0.23 m/s): kSteadyRate allows that much,
  // and the scatter's 4 σ on top for a noisy camera. A bracket turning at 0.25°/s drifted 9 mm a second.
  const size_t n = run_residuals_.size(), first = n / 2;
  if (first == 0) return true;
  Eigen::Vector2d mean[2] = {Eigen::Vector2d::Zero(), Eigen::Vector2d::Zero()};
  double mean_us[2] = {0, 0};
  for (size_t i = 0; i < n; ++i) {
    mean[i >= first] += run_residuals_[i];
    mean_us[i >= first] += double(run_captures_us_[i]);
  }
  const double count[2] = {double(first), double(n - first)};
  for (int h = 0; h < 2; ++h) {
    mean[h] /= count[h];
    mean_us[h] /= count[h];
  }
  Eigen::Vector2d squares = Eigen::Vector2d::Zero();
  for (size_t i = 0; i < n; ++i)
    squares += (run_residuals_[i] - mean[i >= first]).cwiseAbs2();
  const Eigen::Vector2d scatter = (squares / double(std::max<size_t>(1, n - 2))).cwiseSqrt();
  const Eigen::Vector2d kSteadyRate(0.2 * M_PI / 180, 0.002);  // rad/s, m/s
  const Eigen::Vector2d allowed = (kSteadyRate * (mean_us[1] - mean_us[0]) * 1e-6)
                                      .cwiseMax(4 * std::sqrt(1 / count[0] + 1 / count[1]) * scatter);
  return ((mean[1] - mean[0]).cwiseAbs().array() <= allowed.array()).all();
}

PoseFilter::Update PoseFilter::correct(std::uint64_t capture_us, double heading_rad, double lateral_m) {
  const Update update = correct(track_, capture_us, heading_rad, lateral_m);
  if (update == Update::kApplied) {
    candidate_.reset();  // the filter agrees with the camera again
    origin_.reset();
  }
  if (update != Update::kGated) return update;
  size_t at = 0;
  if (candidate_ && state_at(*origin_, capture_us, at) &&
      correct(*candidate_, capture_us, heading_rad, lateral_m) == Update::kApplied) {
    ++candidate_frames_;
    const FilterState& carried = origin_->states[at];
    run_residuals_.emplace_back(std::remainder(heading_rad - carried.mean(2), 2 * M_PI),
                                lateral_m - carried.mean(0));
    run_captures_us_.push_back(capture_us);
  } else {
    // The first gated frame, or one that disagrees with the run before it too: a new run starts from it.
    start_run(capture_us, heading_rad, lateral_m);
  }
  size_t index = 0;
  if (state_at(track_, capture_us, index))
    dispute_ = {lateral_m - track_.states[index].mean(0),
                std::remainder(heading_rad - track_.states[index].mean(2), 2 * M_PI)};
  if (candidate_frames_ >= settings_.relocalise_frames &&
      capture_us >= candidate_first_capture_us_ + std::uint64_t(settings_.relocalise_after_s * 1e6)) {
    if (!run_steady()) {
      start_run(capture_us, heading_rad, lateral_m);  // a camera drifting off, not a robot moved
    } else {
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
