// Dead reckoning and the thesis' fusion schemes; see odometry.h.
#include "core/odometry/odometry.h"

#include <cmath>
#include <iterator>

namespace aumer::odometry {

void EncoderOdometry::update(std::int32_t left_counts, std::int32_t right_counts) {
  if (last_left_) {
    const double metres_per_count =
        2.0 * M_PI * geometry_.wheel_radius_m / geometry_.counts_per_wheel_rev;  // C_m
    // Counter differences wrap like the 32-bit counters they come from.
    const double du_left =
        metres_per_count * static_cast<std::int32_t>(static_cast<std::uint32_t>(left_counts) -
                                                     static_cast<std::uint32_t>(*last_left_));
    const double du_right =
        metres_per_count * static_cast<std::int32_t>(static_cast<std::uint32_t>(right_counts) -
                                                     static_cast<std::uint32_t>(*last_right_));
    const double dU = 0.5 * (du_left + du_right);                                    // eq. 4.91
    pose_.heading_rad += (du_right - du_left) / (2.0 * geometry_.half_wheelbase_m);  // eqs. 4.87, 4.92
    pose_.x_m += -dU * std::sin(pose_.heading_rad);                                  // eq. 4.88 (θ from Y_w)
    pose_.y_m += dU * std::cos(pose_.heading_rad);                                   // eq. 4.89
  }
  last_left_ = left_counts;
  last_right_ = right_counts;
}

void VelocityOdometry::update(double left_radps, double right_radps, double dt_s) {
  const double v = 0.5 * geometry_.wheel_radius_m * (left_radps + right_radps);
  const double omega =
      0.5 * geometry_.wheel_radius_m / geometry_.half_wheelbase_m * (right_radps - left_radps);
  const double theta = pose_.heading_rad;
  if (std::abs(omega) > 1e-9) {
    const double next = theta + omega * dt_s;  // eq. 4.81
    // eqs. 4.82–4.83 with θ from Y_w: the velocity is (−v sin θ, v cos θ).
    pose_.x_m += v / omega * (std::cos(next) - std::cos(theta));
    pose_.y_m += v / omega * (std::sin(next) - std::sin(theta));
    pose_.heading_rad = next;
  } else {
    pose_.x_m += -v * std::sin(theta) * dt_s;  // eqs. 4.84–4.86
    pose_.y_m += v * std::cos(theta) * dt_s;
  }
}

Pose2 carried_onto(const Pose2& p, const Pose2& odometry_then, const Pose2& corrected_then) {
  const double turn = corrected_then.heading_rad - odometry_then.heading_rad;
  const double dx = p.x_m - odometry_then.x_m, dy = p.y_m - odometry_then.y_m;
  const double c = std::cos(turn), s = std::sin(turn);
  return {corrected_then.x_m + c * dx - s * dy, corrected_then.y_m + s * dx + c * dy, p.heading_rad + turn};
}

FusionScheme::FusionScheme(std::string name, bool from_encoders, VisionUse use, const OdometryGeometry& g,
                           VisionTime when)
    : name_(std::move(name)),
      from_encoders_(from_encoders),
      use_(use),
      when_(when),
      encoder_(g),
      velocity_(g) {}

void FusionScheme::reset(const Pose2& pose) {
  encoder_.reset(pose);
  velocity_.reset(pose);
  history_.clear();
}

namespace {
constexpr std::uint64_t kKeptUs = 10000000;  // the odometry kept for captures: 10 s
}  // namespace

void FusionScheme::on_telemetry(std::int32_t left_counts, std::int32_t right_counts, double left_radps,
                                double right_radps, double dt_s, std::uint64_t stamp_us) {
  if (from_encoders_)
    encoder_.update(left_counts, right_counts);
  else
    velocity_.update(left_radps, right_radps, dt_s);
  if (when_ != VisionTime::kCapture) return;
  history_.push_back({stamp_us, pose()});
  while (history_.size() > 1 && history_.front().stamp_us + kKeptUs < stamp_us)
    history_.pop_front();
}

void FusionScheme::on_vision(double heading_rad, double lateral_m, std::uint64_t capture_us) {
  if (use_ == VisionUse::kNone) return;
  // The first sample after the capture; the odometry's pose at the capture lies between it and the one
  // before (interpolated: telemetry comes every 66 ms, and the sample before a capture can be most of that
  // older, its heading a turn behind).
  auto after = history_.begin();
  while (after != history_.end() && after->stamp_us <= capture_us)
    ++after;
  if (when_ != VisionTime::kCapture || after == history_.begin() || history_.empty()) {
    Pose2& pose = odometry_pose();  // on arrival, or a capture older than the odometry kept
    pose.heading_rad = heading_rad;
    if (use_ == VisionUse::kHeadingAndLateral) pose.x_m = lateral_m;
    if (!history_.empty()) history_.back().pose = pose;
    return;
  }
  const Sample& before = *std::prev(after);
  Pose2 odometry_then = before.pose;
  if (after != history_.end()) {
    const double f = double(capture_us - before.stamp_us) / double(after->stamp_us - before.stamp_us);
    odometry_then.x_m += f * (after->pose.x_m - before.pose.x_m);
    odometry_then.y_m += f * (after->pose.y_m - before.pose.y_m);
    // Wrapped: a corrected sample's heading can differ from the one before by a turn (review).
    odometry_then.heading_rad +=
        f * std::remainder(after->pose.heading_rad - before.pose.heading_rad, 2 * M_PI);
  }
  Pose2 corrected_then = odometry_then;
  corrected_then.heading_rad = heading_rad;
  if (use_ == VisionUse::kHeadingAndLateral) corrected_then.x_m = lateral_m;
  for (auto it = after; it != history_.end(); ++it)
    it->pose = carried_onto(it->pose, odometry_then, corrected_then);
  odometry_pose() = carried_onto(odometry_pose(), odometry_then, corrected_then);
  // The corrected pose is a sample too: a second frame captured in the same telemetry interval (a camera
  // faster than the telemetry) interpolates from it, not from the uncorrected one before (review: the first
  // correction was counted again, x 0.2348 for 0.2000).
  history_.insert(after, {capture_us, corrected_then});
  while (history_.size() > 1 && history_.front().stamp_us + kKeptUs < history_.back().stamp_us)
    history_.pop_front();  // frames without telemetry add samples too (review)
}

const Pose2& FusionScheme::pose() const {
  return from_encoders_ ? encoder_.pose() : velocity_.pose();
}

}  // namespace aumer::odometry
