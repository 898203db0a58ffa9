// Differential-drive kinematics (thesis §4.2, eqs. 4.1–4.14) in the conventions of CONVENTIONS.md: heading θ
// counter-clockwise from Y_w, so the vehicle moves along (−sin θ, cos θ). (The thesis writes ẋ = v·cos θ,
// eqs. 4.5–4.8, for θ measured from X; with θ from Y_w, as it defines θ, the components swap.)
#pragma once

namespace aumer::model {

struct BodyVelocity {
  double v_mps = 0.0;        // forward speed of the axle midpoint
  double omega_radps = 0.0;  // yaw rate, counter-clockwise positive
};

struct WheelSpeeds {
  double left_radps = 0.0;
  double right_radps = 0.0;
};

struct DriveGeometry {
  double wheel_radius_m = 0.088;        // Table 4.1
  double half_wheelbase_m = 0.2064;     // Table 4.1
  double max_wheel_speed_radps = 2.94;  // steady speed at 12 V under load (§4.3.4)
};

// eq. 4.11: (v, ω) = Λ(r, b)·(φ̇_l, φ̇_r).
BodyVelocity forward_kinematics(const DriveGeometry& g, const WheelSpeeds& w);
// Inverse of eq. 4.11: φ̇_l = (v − b·ω)/r, φ̇_r = (v + b·ω)/r.
WheelSpeeds inverse_kinematics(const DriveGeometry& g, const BodyVelocity& b);
// eq. 4.12: κ = ω / v (1/m); ±infinity when turning on the spot.
double curvature(const BodyVelocity& b);

// Velocity scaling that keeps the curvature when a wheel would saturate (§4.2.1): both v and ω are divided by
// σ = max(1, |φ̇_l|/φ̇_max, |φ̇_r|/φ̇_max). The thesis' σ = max(|v|/v_max, |ω|/ω_max, 1) bounds v and ω
// separately and can still ask one wheel for more than it has: with v_max = r·φ̇_max and ω_max = v_max/b (eq.
// 4.14's OCR reads (r/b)·v_max, not a turn rate), v = 0.75·v_max with ω = 0.75·ω_max has σ = 1 there but
// needs (v + b·ω)/r = 1.5·φ̇_max on the outer wheel; bounding the wheels themselves is what keeps the path.
BodyVelocity scale_to_wheel_limits(const DriveGeometry& g, const BodyVelocity& desired,
                                   double* sigma = nullptr);

}  // namespace aumer::model
